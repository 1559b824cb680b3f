"""Data layer: the point container, the taxonomy, file I/O, dataset loaders and the
synthetic indoor benchmark.

Names load on first use, so that importing the taxonomy (e.g. for ``hybrid --help``)
does not load the I/O libraries.
"""

_LAZY = {"LabeledCloud": "cloud", "Taxonomy": "taxonomy", "DEFAULT_TAXONOMY": "taxonomy",
         "SUPPORTED_EXTENSIONS": "formats", "WRITABLE_EXTENSIONS": "formats",
         "read_cloud": "io", "read_fields": "io",
         "write_cloud": "io"}

__all__ = list(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"hybrid.data.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'hybrid.data' has no attribute {name!r}")
