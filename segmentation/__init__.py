"""Oversegmentation of point clouds by normal- and colour-based region growing
([DetSMRF], Algorithm 1), with the segment adjacency graph and quality metrics.

Stands alone: numpy, scipy, numba, pykdtree and :mod:`estimator_base` (no torch, no
``hybrid``).
Names load on first use, so that reading :mod:`segmentation.presets` (e.g. for a
command line's help) does not compile or load numba.

>>> from segmentation import RegionGrowing, region_growing, Segmentation, PRESETS
"""

import importlib

#: Public name -> the module of this package that defines it.
_LAZY = {
    "PRESETS": "presets",
    "RegionGrowing": "estimator",
    "Segmentation": "segmentation",
    "achievable_segmentation_accuracy": "metrics",
    "auto_sparse_radius": "filtering",
    "auto_voxel_size": "thinning",
    "boundary_recall_precision": "metrics",
    "count_instances": "instances",
    "estimate_normals": "normals",
    "evaluate_segmentation": "metrics",
    "knn": "neighbors",
    "region_growing": "estimator",
    "segment_adjacency": "graph",
    "segment_count": "metrics",
    "spatial_order": "neighbors",
    "thin_to": "thinning",
    "sparse_filter": "filtering",
    "undersegmentation_error": "metrics",
    "voxel_thin": "thinning",
}

__all__ = list(_LAZY)


# PEP 562 lazy names: a deliberate twin of rules/__init__.py (the packages stand alone)
def __getattr__(name: str) -> object:
    if name in _LAZY:
        value = getattr(importlib.import_module(f"segmentation.{_LAZY[name]}"), name)
        globals()[name] = value  # later reads skip this function
        return value
    raise AttributeError(f"module 'segmentation' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
