"""Oversegmentation of point clouds by normal- and colour-based region growing
(seed 001, Algorithm 1), with the segment adjacency graph and quality metrics.

Stands alone: numpy, scipy, numba and pykdtree only (no torch, no ``hybrid``).

>>> from segmentation import RegionGrowing, region_growing, Segmentation, PRESETS
"""

from segmentation.filtering import auto_sparse_radius, sparse_filter
from segmentation.graph import segment_adjacency
from segmentation.metrics import (
    achievable_segmentation_accuracy,
    boundary_recall_precision,
    evaluate_segmentation,
    segment_count,
    undersegmentation_error,
)
from segmentation.neighbors import knn, spatial_order
from segmentation.normals import estimate_normals
from segmentation.region_growing import PRESETS, RegionGrowing, region_growing
from segmentation.segmentation import Segmentation
from segmentation.thinning import auto_voxel_size, thin_to, voxel_thin

__all__ = [
    "PRESETS",
    "RegionGrowing",
    "Segmentation",
    "achievable_segmentation_accuracy",
    "auto_sparse_radius",
    "auto_voxel_size",
    "boundary_recall_precision",
    "estimate_normals",
    "evaluate_segmentation",
    "knn",
    "region_growing",
    "segment_adjacency",
    "segment_count",
    "spatial_order",
    "thin_to",
    "sparse_filter",
    "undersegmentation_error",
    "voxel_thin",
]
