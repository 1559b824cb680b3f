"""One module per point-cloud file format, behind :mod:`hybrid.data.formats`.

Each module has ``read(path) -> (fields, meta)`` and (except read-only formats)
``write(tmp, fields, cloud, binary)``; :func:`hybrid.data.io.read_cloud` and
:func:`~hybrid.data.io.write_cloud` dispatch on the extension and are the public
entry points. Shared column handling, size checks and the text formatter live in
:mod:`hybrid.data.fileformats.common`.
"""
