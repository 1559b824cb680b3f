"""The point-cloud file formats of :mod:`hybrid.data.io`, by extension (importing this
loads nothing heavy, so the command line can list them in ``--help``)."""

#: Formats of the labeled clouds `hybrid label --format` writes
#: (:func:`hybrid.report.outputs.write_outputs`).
CLOUD_FORMATS: tuple[str, ...] = ("ply", "npz", "las")

#: Extensions :func:`hybrid.data.io.read_cloud` and :func:`~hybrid.data.io.write_cloud`
#: understand (case-insensitive).
SUPPORTED_EXTENSIONS: tuple[str, ...] = (".ply", ".pcd", ".txt", ".xyz", ".npy", ".npz",
                                         ".las", ".laz")
