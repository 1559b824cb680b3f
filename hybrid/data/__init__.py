"""Data layer: the point container, the taxonomy, file I/O, dataset loaders and the
synthetic indoor benchmark."""

from hybrid.data.cloud import LabeledCloud
from hybrid.data.io import SUPPORTED_EXTENSIONS, read_cloud, read_fields, write_cloud
from hybrid.data.taxonomy import DEFAULT_TAXONOMY, Taxonomy

__all__ = ["LabeledCloud", "Taxonomy", "DEFAULT_TAXONOMY", "SUPPORTED_EXTENSIONS", "read_cloud",
           "read_fields", "write_cloud"]
