"""The parameter presets of :class:`segmentation.RegionGrowing`.

Plain Python values with no heavy import, so that a command line can print them in its
help text without loading numba.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

__all__ = ["PRESETS", "PARAMETERS"]

#: The parameters a preset sets, in the order of :class:`segmentation.RegionGrowing`.
PARAMETERS: tuple[str, ...] = (
    "k", "theta_deg", "color_threshold", "curvature_threshold", "min_size",
    "merge_color_threshold", "merge_theta_deg", "sparse_k", "sparse_radius", "voxel_size")

#: Parameter sets. ``paper`` is [DetSMRF] (theta=7 deg, d=30, q=30, 40 neighbours within
#: 1 cm); the paper gives no k, curvature or region-colour threshold, so those are PCL's
#: usual values (30 neighbours, curvature 0.05) and a small colour threshold (10; PCL's
#: tutorial uses 5). ``auto`` keeps the paper's thresholds but
#:
#: * derives the sparse-filter radius from the cloud (``sparse_radius=None``: 10 x the
#:   median distance to the 4th neighbour, :func:`segmentation.auto_sparse_radius`),
#:   because the paper's 40 within 1 cm deletes nearly every point below RGB-D-fusion
#:   density (it keeps 0.6 % of a 100k-point and 4 % of a 1M-point synthetic office);
#: * uses k=15: a neighbourhood of 30 at S3DIS-like spacing (~3 cm) spans ~10 cm, which
#:   blurs the normals of thin steps (a board 3 cm in front of a wall merges into it:
#:   ASA 0.944 vs 0.997 on the 100k-point office), and it halves the k-NN cost;
#: * gates colour merging by normals (15 deg), so that equally white walls and
#:   ceilings stay apart;
#: * thins clouds of more than 1.5M points on a voxel grid back to about 1.5M
#:   representatives (``voxel_size=None``, :mod:`segmentation.thinning`): finer
#:   sampling resolves the range noise, not the surfaces.
PRESETS: Mapping[str, Mapping[str, Any]] = MappingProxyType({
    "paper": MappingProxyType({
        "k": 30, "theta_deg": 7.0, "color_threshold": 30.0, "curvature_threshold": 0.05,
        "min_size": 30, "merge_color_threshold": 10.0, "merge_theta_deg": None,
        "sparse_k": 40, "sparse_radius": 0.01, "voxel_size": 0.0,
    }),
    "auto": MappingProxyType({
        "k": 15, "theta_deg": 7.0, "color_threshold": 30.0, "curvature_threshold": 0.05,
        "min_size": 30, "merge_color_threshold": 10.0, "merge_theta_deg": 15.0,
        "sparse_k": 4, "sparse_radius": None, "voxel_size": None,
    }),
})
