"""hybrid.data.io: round trips per format, interop with Open3D/plyfile/laspy, clear errors."""

import logging
import os

import laspy
import numpy as np
import open3d as o3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from plyfile import PlyData, PlyElement

from hybrid.data import LabeledCloud
from hybrid.data.io import (
    CANONICAL_FIELDS,
    WRITABLE_EXTENSIONS,
    format_rows,
    read_cloud,
    read_fields,
    write_cloud,
)
from hybrid.errors import InputError

FULL = (".ply", ".pcd", ".npz", ".las", ".laz")  # hold every field and extras
TABLE = (".txt", ".xyz", ".npy")  # x y z [r g b [label]]
# worst coordinate error per (extension, binary): text has 6 decimals, LAS 1e-5 m units
XYZ_TOL = {".las": 1e-5, ".laz": 1e-5}


def make_cloud(n, seed=0, scene=2):
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(n, 3))
    return LabeledCloud(
        xyz=rng.uniform(-20, 20, (n, 3)), rgb=rng.integers(0, 256, (n, 3)),
        normals=normals / np.linalg.norm(normals, axis=1, keepdims=True),
        labels=rng.integers(-1, 15, n), instances=rng.integers(-1, 50, n),
        scene=scene, name="room",
    )


def extras(n, seed=0):
    rng = np.random.default_rng(seed + 1)
    return {"segment": rng.integers(0, 1000, n), "curvature": rng.random(n).astype(np.float32)}


def tolerance(ext, binary):
    if ext in XYZ_TOL:
        return XYZ_TOL[ext]
    text = ext in (".txt", ".xyz") or (ext in (".ply", ".pcd") and not binary)
    return 5e-7 + 1e-6 if text else 0.0


@pytest.mark.parametrize("n", [1, 2, 31, 33])
@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("ext", FULL)
def test_round_trip_every_field(tmp_path, ext, binary, n):
    cloud, extra = make_cloud(n), extras(n)
    path = write_cloud(tmp_path / f"room{ext}", cloud, extra=extra, binary=binary)
    assert path == tmp_path / f"room{ext}" and path.is_file()
    back = read_cloud(path)
    tol = tolerance(ext, binary)
    np.testing.assert_allclose(back.xyz, cloud.xyz, atol=tol, rtol=0)
    np.testing.assert_allclose(back.normals, cloud.normals, atol=max(tol, 1e-6) if tol else 0)
    np.testing.assert_array_equal(back.rgb, cloud.rgb)
    np.testing.assert_array_equal(back.labels, cloud.labels)
    np.testing.assert_array_equal(back.instances, cloud.instances)
    fields = read_fields(path)
    assert set(CANONICAL_FIELDS) | set(extra) <= set(fields)
    np.testing.assert_array_equal(fields["segment"], extra["segment"])
    np.testing.assert_allclose(fields["curvature"], extra["curvature"], atol=1e-6)
    if ext == ".npz":  # the only format that keeps the scene and the name
        assert (back.scene, back.name) == (cloud.scene, cloud.name)
    else:
        assert (back.scene, back.name) == (-1, "room")


@pytest.mark.parametrize("n", [1, 2, 33])
@pytest.mark.parametrize("ext", TABLE)
def test_round_trip_table_formats(tmp_path, ext, n):
    cloud = make_cloud(n)
    back = read_cloud(write_cloud(tmp_path / f"r{ext}", cloud))
    np.testing.assert_allclose(back.xyz, cloud.xyz, atol=tolerance(ext, False), rtol=0)
    np.testing.assert_array_equal(back.rgb, cloud.rgb)
    np.testing.assert_array_equal(back.labels, cloud.labels)
    assert back.normals is None and back.instances is None


@pytest.mark.parametrize("ext", TABLE)
def test_table_formats_report_what_they_cannot_store(tmp_path, ext, caplog):
    cloud = make_cloud(4)
    with caplog.at_level(logging.WARNING, logger="hybrid.data.io"):
        write_cloud(tmp_path / f"r{ext}", cloud, extra={"segment": np.arange(4)})
    assert "not written: normals, instances, segment" in caplog.text
    assert str(tmp_path / f"r{ext}") in caplog.text  # the target, not a temp file


@pytest.mark.parametrize("ext", TABLE)
def test_table_formats_without_colour(tmp_path, ext):
    xyz_only = LabeledCloud(np.arange(6.0).reshape(2, 3))
    back = read_cloud(write_cloud(tmp_path / f"a{ext}", xyz_only))
    assert back.rgb is None and back.labels is None
    labels_only = LabeledCloud(np.arange(6.0).reshape(2, 3), labels=[3, -1])
    back = read_cloud(write_cloud(tmp_path / f"b{ext}", labels_only))
    np.testing.assert_array_equal(back.rgb, 0)  # black fills the colour columns
    np.testing.assert_array_equal(back.labels, [3, -1])


def test_s3dis_style_text_rows(tmp_path):
    path = tmp_path / "room.txt"
    path.write_text("1.000 2.000 3.000 10 20 30\n-4.5 0 1e-3 255 0 7\n")
    c = read_cloud(path)
    np.testing.assert_allclose(c.xyz, [[1, 2, 3], [-4.5, 0, 0.001]])
    np.testing.assert_array_equal(c.rgb, [[10, 20, 30], [255, 0, 7]])
    labeled = tmp_path / "labeled.xyz"
    labeled.write_text("0 0 0 1 2 3 4\n1 1 1 5 6 7 -1\n")
    np.testing.assert_array_equal(read_cloud(labeled).labels, [4, -1])


def test_uppercase_extension(tmp_path):
    back = read_cloud(write_cloud(tmp_path / "ROOM.PLY", make_cloud(3)))
    assert len(back) == 3


# --- interop with reference implementations ------------------------------------------


@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("ext", [".ply", ".pcd"])
def test_open3d_reads_what_we_write(tmp_path, ext, binary):
    cloud = make_cloud(31)
    path = write_cloud(tmp_path / f"r{ext}", cloud, extra=extras(31), binary=binary)
    pcd = o3d.io.read_point_cloud(str(path))
    np.testing.assert_allclose(np.asarray(pcd.points), cloud.xyz, atol=2e-6)
    np.testing.assert_allclose(np.asarray(pcd.colors) * 255, cloud.rgb, atol=1e-3)
    np.testing.assert_allclose(np.asarray(pcd.normals), cloud.normals, atol=2e-6)


@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("ext", [".ply", ".pcd"])
def test_we_read_what_open3d_writes(tmp_path, ext, binary):
    rng = np.random.default_rng(3)
    pcd = o3d.geometry.PointCloud()
    pcd.points = o3d.utility.Vector3dVector(rng.uniform(-5, 5, (33, 3)))
    pcd.colors = o3d.utility.Vector3dVector(rng.integers(0, 256, (33, 3)) / 255.0)
    pcd.normals = o3d.utility.Vector3dVector(rng.normal(size=(33, 3)))
    path = tmp_path / f"o3d{ext}"
    assert o3d.io.write_point_cloud(str(path), pcd, write_ascii=not binary)
    c = read_cloud(path)
    np.testing.assert_allclose(c.xyz, np.asarray(pcd.points), atol=1e-5)
    np.testing.assert_array_equal(c.rgb, np.rint(np.asarray(pcd.colors) * 255))
    np.testing.assert_allclose(c.normals, np.asarray(pcd.normals), atol=1e-5)


def test_plyfile_double_coordinates_and_odd_properties(tmp_path):
    v = np.zeros(3, dtype=[("x", "f8"), ("y", "f8"), ("z", "f8"), ("label", "u1"),
                           ("segment", "i2"), ("alpha", "u1")])
    v["x"] = [0.1, 0.2, 0.3]
    v["label"] = [0, 1, 14]
    v["segment"] = [7, 7, 9]
    face = np.zeros(1, dtype=[("vertex_indices", "i4", (3,))])
    path = tmp_path / "mesh.ply"
    PlyData([PlyElement.describe(v, "vertex"), PlyElement.describe(face, "face")],
            byte_order=">").write(str(path))  # big-endian too
    fields = read_fields(path)
    assert set(fields) == {"xyz", "labels", "segment", "alpha"}
    np.testing.assert_array_equal(fields["segment"], [7, 7, 9])
    c = read_cloud(path)
    np.testing.assert_allclose(c.xyz[:, 0], [0.1, 0.2, 0.3], rtol=1e-6)
    np.testing.assert_array_equal(c.labels, [0, 1, 14])


@pytest.mark.parametrize("with_faces", [False, True])
def test_ascii_ply_written_by_plyfile(tmp_path, with_faces):
    v = np.zeros(4, dtype=[("x", "f4"), ("y", "f4"), ("z", "f8"), ("red", "u1"), ("green", "u1"),
                           ("blue", "u1"), ("label", "i4"), ("segment", "i2")])
    v["x"] = [0.5, -1.25, 3, 4]
    v["red"] = [0, 255, 7, 8]
    v["label"] = [-1, 0, 14, 3]
    v["segment"] = [-3, 2, 2, 30000]
    elements = [PlyElement.describe(v, "vertex")]
    if with_faces:  # not the fast path: plyfile parses it
        elements.append(PlyElement.describe(
            np.array([([0, 1, 2],)], dtype=[("vertex_indices", "i4", (3,))]), "face"))
    path = tmp_path / "ascii.ply"
    PlyData(elements, text=True, comments=["made by a test"]).write(str(path))
    fields = read_fields(path)
    np.testing.assert_array_equal(fields["xyz"][:, 0], v["x"])
    np.testing.assert_array_equal(fields["rgb"][:, 0], v["red"])
    np.testing.assert_array_equal(fields["labels"], v["label"])
    np.testing.assert_array_equal(fields["segment"], v["segment"])
    assert fields["segment"].dtype == np.int16 and fields["rgb"].dtype == np.uint8


def test_truncated_ascii_ply(tmp_path):
    path = write_cloud(tmp_path / "r.ply", make_cloud(10), binary=False)
    path.write_bytes(path.read_bytes().rsplit(b"\n", 4)[0] + b"\n")
    with pytest.raises(InputError, match=r"r\.ply is truncated: header says 10 vertices, found 7"):
        read_cloud(path)


def test_pcd_written_by_hand(tmp_path):
    path = tmp_path / "hand.pcd"
    packed = float(np.array([(10 << 16) | (20 << 8) | 30], np.uint32).view(np.float32)[0])
    path.write_text(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb _ hist label\nSIZE 4 4 4 4 1 4 4\n"
        "TYPE F F F F U F I\nCOUNT 1 1 1 1 1 2 1\nWIDTH 2\nHEIGHT 1\n"
        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n"
        f"1 2 3 {packed!r} 0 0.5 1.5 4\n4 5 6 {packed!r} 0 2.5 3.5 -1\n"
    )
    fields = read_fields(path)
    assert set(fields) == {"xyz", "rgb", "hist", "labels"}  # padding '_' dropped
    np.testing.assert_array_equal(fields["rgb"], [[10, 20, 30], [10, 20, 30]])
    np.testing.assert_array_equal(fields["hist"], [[0.5, 1.5], [2.5, 3.5]])
    np.testing.assert_array_equal(fields["labels"], [4, -1])
    np.testing.assert_array_equal(read_cloud(path).xyz, [[1, 2, 3], [4, 5, 6]])


def test_pcd_points_from_width_and_height(tmp_path):
    path = tmp_path / "organised.pcd"
    path.write_text("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 2\nDATA ascii\n"
                    "0 0 0\n1 0 0\n0 1 0\n1 1 0\n")
    assert len(read_cloud(path)) == 4


def test_las_with_8_bit_colours_is_not_rescaled(tmp_path):
    header = laspy.LasHeader(point_format=2, version="1.2")
    las = laspy.LasData(header)
    las.x, las.y, las.z = [0.0, 1.0], [0.0, 1.0], [0.0, 2.0]
    las.red, las.green, las.blue = [10, 255], [20, 0], [30, 7]
    path = tmp_path / "eight.las"
    las.write(str(path))
    c = read_cloud(path)
    np.testing.assert_array_equal(c.rgb, [[10, 20, 30], [255, 0, 7]])
    assert c.labels is None  # LAS classification is not our label space
    assert "classification" in read_fields(path)


def test_las_16_bit_colours_are_rescaled(tmp_path):
    cloud = make_cloud(5)
    path = write_cloud(tmp_path / "c.las", cloud)
    assert laspy.read(str(path)).red.max() > 255  # stored the LAS way
    np.testing.assert_array_equal(read_cloud(path).rgb, cloud.rgb)


def test_las_extras_named_like_standard_dimensions_fill_them(tmp_path):
    extra = {"intensity": np.arange(4), "classification": np.array([2, 2, 6, 1]),
             "seg": np.arange(4) * 10}
    path = write_cloud(tmp_path / "std.las", make_cloud(4), extra=extra)
    las = laspy.read(str(path))
    np.testing.assert_array_equal(las.classification, [2, 2, 6, 1])  # the standard field
    assert "seg" in las.point_format.extra_dimension_names
    assert "intensity" not in las.point_format.extra_dimension_names
    fields = read_fields(path)
    for name, values in extra.items():
        np.testing.assert_array_equal(fields[name], values)


# --- inputs are never modified, outputs are atomic -----------------------------------


@pytest.mark.parametrize("ext", WRITABLE_EXTENSIONS)
def test_reading_never_modifies_the_file(tmp_path, ext):
    path = write_cloud(tmp_path / f"r{ext}", make_cloud(9))
    os.utime(path, ns=(1_000_000_000, 1_000_000_000))
    before = (path.read_bytes(), path.stat().st_mtime_ns)
    read_cloud(path)
    read_fields(path)
    assert (path.read_bytes(), path.stat().st_mtime_ns) == before


def test_failed_write_leaves_the_old_file_and_no_temp(tmp_path):
    path = write_cloud(tmp_path / "r.ply", make_cloud(4))
    before = path.read_bytes()
    with pytest.raises(InputError, match="exceeds the int32 range"):
        write_cloud(path, make_cloud(4), extra={"big": np.full(4, 2**40)})
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.ply"]


# --- errors ----------------------------------------------------------------------------


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"no such file: .*nothing\.ply"):
        read_cloud(tmp_path / "nothing.ply")


@pytest.mark.parametrize("func", [read_cloud, read_fields])
def test_unknown_extension_lists_the_supported_ones(tmp_path, func):
    path = tmp_path / "scan.obj"
    path.write_bytes(b"x")
    with pytest.raises(InputError, match=r"unsupported point-cloud extension '.obj'.*"
                                         r"supported: .ply, .pcd, .txt, .xyz, .npy, .npz, "
                                         r".las, .laz, .e57"):
        func(path)


def test_write_unknown_extension(tmp_path):
    with pytest.raises(InputError, match=r"extension '\(none\)'"):
        write_cloud(tmp_path / "noext", make_cloud(2))


@pytest.mark.parametrize("ext", WRITABLE_EXTENSIONS)
def test_truncated_files(tmp_path, ext):
    path = write_cloud(tmp_path / f"r{ext}", make_cloud(200), extra={"segment": np.arange(200)})
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2] if ext not in (".txt", ".xyz")
                     else data[: len(data) // 2].rsplit(b" ", 1)[0])
    with pytest.raises(InputError, match=str(path.name)):
        read_cloud(path)


@pytest.mark.parametrize("ext", [".ply", ".pcd", ".npy", ".npz", ".las", ".laz"])
def test_garbage_files(tmp_path, ext):
    path = tmp_path / f"junk{ext}"
    path.write_bytes(np.random.default_rng(0).integers(0, 256, 300, dtype=np.uint8).tobytes())
    with pytest.raises(InputError, match=r"junk"):
        read_cloud(path)


def test_corrupt_messages_are_one_line(tmp_path):
    path = tmp_path / "junk.ply"
    path.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 10\n"
                     b"property float x\nproperty float y\nproperty float z\nend_header\n\x00\x01")
    with pytest.raises(InputError, match="corrupt or truncated .ply file") as info:
        read_cloud(path)
    assert "\n" not in str(info.value)


def test_nan_coordinates(tmp_path):
    v = np.zeros(3, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    v["x"][1] = np.nan
    path = tmp_path / "nan.ply"
    PlyData([PlyElement.describe(v, "vertex")]).write(str(path))
    assert np.isnan(read_fields(path)["xyz"]).sum() == 1  # raw access keeps them
    with pytest.raises(InputError, match=r"nan\.ply: .*1 points with NaN/inf coordinates"):
        read_cloud(path)


@pytest.mark.parametrize(("name", "content"), [
    ("empty.txt", b""), ("blank.xyz", b"\n\n"),
    ("empty.ply", b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                  b"property float y\nproperty float z\nend_header\n"),
    ("empty.pcd", b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 0\nDATA ascii\n"),
])
def test_empty_clouds(tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(InputError, match=r"is empty \(0 points\)"):
        read_cloud(path)


def test_empty_npy(tmp_path):
    np.save(tmp_path / "e.npy", np.zeros((0, 3)))
    with pytest.raises(InputError, match=r"e\.npy: .*empty"):
        read_cloud(tmp_path / "e.npy")


@pytest.mark.parametrize(("text", "match"), [
    ("1 2 3 4\n", r"expected rows x y z \[r g b \[label\]\] \(3, 6 or 7 columns\)"),
    ("1 2 3 4 5 6 7.5\n", r"column 7 \(label\) must hold integers"),
    ("1 2 3\nx y z\n", "corrupt or truncated .txt file"),
    ("1 2 3\n1 2 3 4 5 6\n", "corrupt or truncated .txt file"),
])
def test_bad_text_rows(tmp_path, text, match):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(InputError, match=match):
        read_cloud(path)


@pytest.mark.parametrize(("array", "match"), [
    (np.zeros((3, 4)), r"\(3, 6 or 7 columns\), got shape \(3, 4\)"),
    (np.zeros(3), r"got shape \(3,\)"),
    (np.array([["a", "b", "c"]]), "expected a numeric array, got dtype <U1"),
])
def test_bad_npy(tmp_path, array, match):
    np.save(tmp_path / "bad.npy", array)
    with pytest.raises(InputError, match=match):
        read_cloud(tmp_path / "bad.npy")


def test_npz_problems(tmp_path, caplog):
    np.savez(tmp_path / "noxyz.npz", points=np.zeros((2, 3)))
    with pytest.raises(InputError, match=r"has no 'xyz' array \(found: points\)"):
        read_cloud(tmp_path / "noxyz.npz")
    np.savez(tmp_path / "short.npz", xyz=np.zeros((3, 3)), labels=np.zeros(2))
    with pytest.raises(InputError, match=r"'labels' has shape \(2,\) but xyz has 3 rows"):
        read_cloud(tmp_path / "short.npz")
    np.savez(tmp_path / "meta.npz", xyz=np.zeros((3, 3)), calibration=np.eye(4))
    with caplog.at_level(logging.WARNING, logger="hybrid.data.io"):
        fields = read_fields(tmp_path / "meta.npz")
    assert set(fields) == {"xyz"}
    assert "skipping array 'calibration' of shape (4, 4)" in caplog.text


@pytest.mark.parametrize(("header", "match"), [
    ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_compressed\n",
     r"truncated: no compressed-data sizes after the header"),
    ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA packed\n",
     r"'DATA packed' is not a PCD data kind; expected ascii, binary or binary_compressed"),
    ("FIELDS x y z\nSIZE 4 4 4\nPOINTS 1\nDATA ascii\n", "PCD header lacks TYPE"),
    ("FIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n", "differ in length"),
    ("FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nPOINTS 1\nDATA ascii\n",
     "unsupported PCD field types F2"),
    ("VERSION 0.7\nFIELDS x y z\n", "not a PCD file: no 'DATA' header line"),
    ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 3\nDATA ascii\n0 0 0\n",
     "truncated: header says 3 points, found 1"),
    ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 3\nDATA binary\n\x00\x00",
     r"declares 3 points of 12 bytes \(36 bytes\) but the file holds 2"),
    ("FIELDS x y\nSIZE 4 4\nTYPE F F\nPOINTS 1\nDATA ascii\n0 0\n", r"no x, y, z columns"),
    ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n0 0\n",
     "expected 3 columns per row, found 2"),
])
def test_bad_pcd(tmp_path, header, match):
    path = tmp_path / "bad.pcd"
    path.write_bytes(header.encode("latin-1"))
    with pytest.raises(InputError, match=match):
        read_cloud(path)


def test_pcd_header_not_ascii(tmp_path):
    path = tmp_path / "bad.pcd"
    path.write_bytes("FIELDS x y z é\nDATA ascii\n".encode())
    with pytest.raises(InputError, match="PCD header is not ascii"):
        read_cloud(path)


def test_ply_without_vertices(tmp_path):
    e = np.zeros(1, dtype=[("a", "f4")])
    PlyData([PlyElement.describe(e, "thing")]).write(str(tmp_path / "t.ply"))
    with pytest.raises(InputError, match="has no 'vertex' element"):
        read_cloud(tmp_path / "t.ply")


@pytest.mark.parametrize(("cloud", "extra", "match"), [
    ("not a cloud", None, "write_cloud needs a LabeledCloud, got str"),
    (None, [1, 2], "extra must be a mapping name -> array, got list"),
    (None, {"label": np.zeros(3)}, "extra field name 'label' is invalid"),
    (None, {"red": np.zeros(3)}, "extra field name 'red' is invalid"),
    (None, {"my field": np.zeros(3)}, "extra field name 'my field' is invalid"),
    (None, {"seg": np.zeros(2)}, r"extra field 'seg' must have shape \(3,\), got \(2,\)"),
    (None, {"seg": np.array(["a", "b", "c"])}, "extra field 'seg' must be int or float"),
    (None, {"seg": np.array([0.0, np.nan, 1.0])}, "extra field 'seg' has NaN/inf values"),
])
def test_write_cloud_rejects(tmp_path, cloud, extra, match):
    cloud = make_cloud(3) if cloud is None else cloud
    with pytest.raises(InputError, match=match):
        write_cloud(tmp_path / "x.ply", cloud, extra=extra)
    assert not (tmp_path / "x.ply").exists()


def test_boolean_extra_is_stored_as_uint8(tmp_path):
    path = write_cloud(tmp_path / "b.ply", make_cloud(3), extra={"flag": np.array([1, 0, 1], bool)})
    np.testing.assert_array_equal(read_fields(path)["flag"], [1, 0, 1])


# --- the text formatter ----------------------------------------------------------------


def test_format_rows_by_hand():
    text, offsets = format_rows(np.array([[1.0, -0.25, 255], [-12.3456, 0.0004, 0]]), [3, 2, 0])
    assert text == b"1.000 -0.25 255\n-12.346 0.00 0\n"
    assert offsets.tolist() == [0, 16, len(text)]
    assert text[offsets[1]:offsets[2]] == b"-12.346 0.00 0\n"


def test_format_rows_matches_printf_on_exact_values():
    rng = np.random.default_rng(0)
    values = np.column_stack([rng.integers(-10**6, 10**6, 500) / 1000, rng.integers(0, 256, 500)])
    text, _ = format_rows(values, [3, 0])
    expected = "".join(f"{a:.3f} {b:.0f}\n" for a, b in values)
    assert text.decode() == expected


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=30),
       st.integers(0, 6))
def test_format_rows_parses_back_to_the_rounded_values(values, decimals):
    column = np.array(values)[:, None]
    text, offsets = format_rows(column, [decimals])
    parsed = np.array([float(t) for t in text.split()])
    expected = np.rint(column[:, 0] * 10.0**decimals) / 10.0**decimals
    np.testing.assert_allclose(parsed, expected, rtol=1e-12, atol=0)
    assert offsets[-1] == len(text) and len(offsets) == len(values) + 1


def test_formats_module_lists_what_io_handles():
    from hybrid.data import formats, io

    assert formats.SUPPORTED_EXTENSIONS == io.SUPPORTED_EXTENSIONS == tuple(formats.FORMATS)
