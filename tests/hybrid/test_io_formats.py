"""File formats real scanners write, and hostile headers: PCD binary_compressed (with
PCL's NaN invalid points), ASTM E57 scans merged in their poses, georeferenced float64
coordinates kept exact through a local frame, declared sizes checked before allocating,
ragged text rows refused with their line number."""

from __future__ import annotations

import logging
import struct
import zipfile

import laspy
import numpy as np
import pye57
import pytest
from plyfile import PlyData, PlyElement
from pypcd4 import Encoding, PointCloud

from hybrid.data import LabeledCloud
from hybrid.data.cloud import LOCAL_FRAME_LIMIT
from hybrid.data.io import read_cloud, read_fields, write_cloud
from hybrid.errors import InputError


def make_cloud(n, seed=0, shift=(0.0, 0.0, 0.0)):
    """A labeled cloud whose coordinates are float32 values in [0.5, 20.5) m, so that
    adding a whole number of metres in float64 is exact."""
    rng = np.random.default_rng(seed)
    xyz = (rng.uniform(0, 20, (n, 3)).astype(np.float32) + np.float32(0.5)).astype(np.float64)
    normals = rng.normal(size=(n, 3))
    return LabeledCloud(xyz + np.asarray(shift), rgb=rng.integers(0, 256, (n, 3)),
                        normals=normals / np.linalg.norm(normals, axis=1, keepdims=True),
                        labels=rng.integers(-1, 15, n), instances=rng.integers(-1, 9, n),
                        name="room")


# --- PCD binary_compressed ---------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 33, 1000])
def test_pcd_binary_compressed_round_trip(tmp_path, n):
    cloud = make_cloud(n)
    extra = {"segment": np.arange(n), "curvature": np.linspace(0, 1, n).astype(np.float32)}
    path = write_cloud(tmp_path / "c.pcd", cloud, extra=extra, compress=True)
    assert b"DATA binary_compressed\n" in path.read_bytes()[:400]
    back = read_fields(path)
    np.testing.assert_array_equal(back["xyz"], cloud.xyz)
    np.testing.assert_array_equal(back["rgb"], cloud.rgb)
    np.testing.assert_array_equal(back["normals"], cloud.normals)
    np.testing.assert_array_equal(back["labels"], cloud.labels)
    np.testing.assert_array_equal(back["instances"], cloud.instances)
    np.testing.assert_array_equal(back["segment"], extra["segment"])
    np.testing.assert_array_equal(back["curvature"], extra["curvature"])


def test_compress_is_for_pcd_only(tmp_path):
    with pytest.raises(InputError, match=r"compress applies to \.pcd only"):
        write_cloud(tmp_path / "c.ply", make_cloud(3), compress=True)
    assert not (tmp_path / "c.ply").exists()


@pytest.mark.parametrize("encoding", [Encoding.ASCII, Encoding.BINARY,
                                      Encoding.BINARY_COMPRESSED])
def test_we_read_what_pypcd4_writes(tmp_path, encoding):
    rng = np.random.default_rng(1)
    xyz = rng.normal(size=(50, 3)).astype(np.float32)
    rgb = rng.integers(0, 256, (50, 3)).astype(np.uint32)
    packed = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
    labels = rng.integers(0, 15, 50).astype(np.uint32)
    pc = PointCloud.from_points([xyz[:, 0], xyz[:, 1], xyz[:, 2], packed, labels],
                                ("x", "y", "z", "rgb", "label"),
                                (np.float32, np.float32, np.float32, np.uint32, np.uint32))
    pc.save(tmp_path / "p.pcd", encoding=encoding)
    back = read_cloud(tmp_path / "p.pcd")
    np.testing.assert_array_equal(back.xyz, xyz)
    np.testing.assert_array_equal(back.rgb, rgb)
    np.testing.assert_array_equal(back.labels, labels)


def test_pypcd4_reads_what_we_write_compressed(tmp_path):
    cloud = make_cloud(40)
    path = write_cloud(tmp_path / "c.pcd", cloud, compress=True)
    pc = PointCloud.from_path(path)
    np.testing.assert_array_equal(pc.numpy(("x", "y", "z")), cloud.xyz)
    np.testing.assert_array_equal(pc.numpy(("label",))[:, 0], cloud.labels)


def organised_pcd(path, kind="binary_compressed"):
    """A 4x3 organised scan with PCL's NaN invalid points and a label field."""
    xyz = np.arange(36, dtype=np.float32).reshape(12, 3) / 10 + 1
    invalid = np.array([1, 5, 6, 11])
    xyz[invalid] = np.nan
    labels = np.arange(12, dtype=np.uint32) % 15
    rgb = (np.arange(12, dtype=np.uint32) * 20) << 8  # green only
    header = ("VERSION 0.7\nFIELDS x y z rgb label\nSIZE 4 4 4 4 4\nTYPE F F F U U\n"
              f"COUNT 1 1 1 1 1\nWIDTH 4\nHEIGHT 3\nPOINTS 12\nDATA {kind}\n").encode()
    if kind == "binary_compressed":
        import lzf

        data = xyz[:, 0].tobytes() + xyz[:, 1].tobytes() + xyz[:, 2].tobytes() + \
            rgb.tobytes() + labels.tobytes()
        packed = lzf.compress(data, len(data) + 64)
        body = struct.pack("<II", len(packed), len(data)) + packed
    else:
        rows = np.zeros(12, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<u4"),
                                   ("label", "<u4")])
        rows["x"], rows["y"], rows["z"], rows["rgb"], rows["label"] = *xyz.T, rgb, labels
        body = rows.tobytes()
    path.write_bytes(header + body)
    valid = np.setdiff1d(np.arange(12), invalid)
    return xyz[valid], labels[valid], valid


@pytest.mark.parametrize("kind", ["binary_compressed", "binary"])
def test_organised_pcd_drops_nan_points_and_keeps_labels(tmp_path, caplog, kind):
    path = tmp_path / "scan.pcd"
    xyz, labels, valid = organised_pcd(path, kind)
    with caplog.at_level(logging.WARNING, logger="hybrid.data.io"):
        cloud = read_cloud(path)
    assert "dropped 4 of 12 points with NaN coordinates (organised 4x3 scan)" in caplog.text
    np.testing.assert_array_equal(cloud.xyz, xyz)
    np.testing.assert_array_equal(cloud.labels, labels)
    np.testing.assert_array_equal(cloud.rgb[:, 1], valid * 20)
    assert np.isnan(read_fields(path)["xyz"]).any(axis=1).sum() == 4  # raw: as stored


def test_labels_of_another_label_space_are_left_out(tmp_path, caplog):
    path = tmp_path / "seg.pcd"
    path.write_bytes(b"FIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F U\nPOINTS 2\nDATA ascii\n"
                     b"0 0 0 1\n1 1 1 150\n")
    with caplog.at_level(logging.WARNING, logger="hybrid.data.io"):
        cloud = read_cloud(path)
    assert cloud.labels is None
    assert "label field holds [1, 150], outside the taxonomy's classes [-1, 14]" in caplog.text
    np.testing.assert_array_equal(read_fields(path)["labels"], [1, 150])


@pytest.mark.parametrize(("body", "match"), [
    (struct.pack("<II", 100, 12), r"declares a compressed block \(100 bytes\) but the file "
                                  r"holds 0"),
    (struct.pack("<II", 4, 16) + b"abcd", r"unpacks to 16 bytes but 1 points of 12 bytes need "
                                          r"12"),
    (struct.pack("<II", 4, 12) + b"\xff\xff\xff\xff", r"does not unpack to 12 bytes|corrupt"),
])
def test_corrupt_compressed_pcd(tmp_path, body, match):
    path = tmp_path / "bad.pcd"
    path.write_bytes(b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_compressed\n"
                     + body)
    with pytest.raises(InputError, match=match):
        read_cloud(path)


def test_compressed_pcd_claiming_a_huge_ratio_is_refused_before_unpacking(tmp_path):
    path = tmp_path / "bomb.pcd"
    n = 10**8
    path.write_bytes(b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS %d\nDATA binary_compressed\n"
                     % n + struct.pack("<II", 10, 12 * n) + bytes(10))
    with pytest.raises(InputError, match=r"declares 100000000 points of 12 bytes"):
        read_cloud(path)


# --- E57 ---------------------------------------------------------------------------------


def write_e57(path, scans):
    e57 = pye57.E57(str(path), mode="w")
    for data, rotation, translation in scans:
        e57.write_scan_raw(data, rotation=np.asarray(rotation, float),
                           translation=np.asarray(translation, float))
    e57.close()


def scan_data(n, seed, colors=True, intensity=True):
    rng = np.random.default_rng(seed)
    data = {f"cartesian{c}": rng.uniform(-3, 3, n) for c in "XYZ"}
    if colors:
        data.update({c: rng.integers(0, 256, n).astype(np.uint8)
                     for c in ("colorRed", "colorGreen", "colorBlue")})
    if intensity:
        data["intensity"] = rng.random(n).astype(np.float32)
    return data


def test_e57_scans_merge_in_their_poses(tmp_path):
    a, b = scan_data(30, 0), scan_data(20, 1)
    quarter_turn = [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]  # 90 degrees about z
    write_e57(tmp_path / "site.e57", [(a, [1, 0, 0, 0], [0, 0, 0]),
                                      (b, quarter_turn, [10, 20, 1])])
    cloud = read_cloud(tmp_path / "site.e57")
    xyz_b = np.column_stack([-b["cartesianY"], b["cartesianX"], b["cartesianZ"]]) + [10, 20, 1]
    expected = np.vstack([np.column_stack([a[f"cartesian{c}"] for c in "XYZ"]), xyz_b])
    np.testing.assert_allclose(cloud.xyz, expected, atol=1e-5)
    rgb = np.vstack([np.column_stack([s[c] for c in ("colorRed", "colorGreen", "colorBlue")])
                     for s in (a, b)])
    np.testing.assert_array_equal(cloud.rgb, rgb)
    fields = read_fields(tmp_path / "site.e57")
    np.testing.assert_allclose(fields["intensity"],
                               np.concatenate([a["intensity"], b["intensity"]]), atol=1e-6)


def test_e57_drops_invalid_points_and_fields_not_in_every_scan(tmp_path, caplog):
    a, b = scan_data(10, 0), scan_data(10, 1, colors=False)
    a["cartesianInvalidState"] = (np.arange(10) % 5 == 0).astype(np.int8)
    write_e57(tmp_path / "s.e57", [(a, [1, 0, 0, 0], [0, 0, 0]), (b, [1, 0, 0, 0], [0, 0, 0])])
    with caplog.at_level(logging.WARNING, logger="hybrid.data.io"):
        cloud = read_cloud(tmp_path / "s.e57")
    assert len(cloud) == 18 and cloud.rgb is None
    assert "1 of 2 scans have rgb; it is left out" in caplog.text


def test_e57_without_scans(tmp_path):
    pye57.E57(str(tmp_path / "empty.e57"), mode="w").close()
    with pytest.raises(InputError, match=r"empty\.e57 holds no scan"):
        read_cloud(tmp_path / "empty.e57")


def test_e57_is_read_only_and_garbage_is_one_line(tmp_path):
    with pytest.raises(InputError, match=r"\.e57 files are read only; write one of \.ply"):
        write_cloud(tmp_path / "x.e57", make_cloud(3))
    bad = tmp_path / "junk.e57"
    bad.write_bytes(b"ASTM-E57" + bytes(100))
    with pytest.raises(InputError, match=r"cannot read .*junk\.e57: not a readable E57 file") \
            as info:
        read_cloud(bad)
    assert "\n" not in str(info.value)


# --- georeferenced coordinates -------------------------------------------------------------

UTM = (500_123.0, 4_649_776.0, 312.0)
FAR = (1e7, 1e7, 0.0)


def test_local_frame_keeps_far_coordinates_exact():
    near = make_cloud(500)
    far = make_cloud(500, shift=FAR)
    assert not near.has_origin and near.origin.tolist() == [0, 0, 0]
    np.testing.assert_array_equal(far.origin, FAR)
    np.testing.assert_array_equal(far.xyz, near.xyz)  # the same local coordinates
    np.testing.assert_array_equal(far.world_xyz(), near.xyz.astype(np.float64) + FAR)
    assert "origin=(10000000, 10000000, 0)" in repr(far)
    part = far.select(np.arange(10))
    np.testing.assert_array_equal(part.origin, FAR)
    # a given origin is kept, and a far local cloud moves it further
    stacked = LabeledCloud(far.xyz.astype(np.float64) + 2000.0, origin=far.origin)
    np.testing.assert_array_equal(stacked.origin, np.add(FAR, np.floor(far.xyz.min(0)) + 2000))
    np.testing.assert_allclose(stacked.world_xyz(), far.world_xyz() + 2000, atol=1e-6, rtol=0)


def test_local_frame_limit():
    assert not LabeledCloud(np.full((2, 3), LOCAL_FRAME_LIMIT)).has_origin
    assert LabeledCloud(np.full((2, 3), LOCAL_FRAME_LIMIT + 1)).has_origin


@pytest.mark.parametrize("origin", [[1, 2], [np.nan, 0, 0], "abc"])
def test_bad_origin(origin):
    with pytest.raises(InputError, match="origin must be 3 finite numbers"):
        LabeledCloud(np.zeros((2, 3)), origin=origin)


@pytest.mark.parametrize("shift", [UTM, FAR])
@pytest.mark.parametrize(("ext", "atol"), [(".ply", 0), (".pcd", 0), (".npz", 0),
                                           (".las", 1e-5), (".laz", 1e-5), (".txt", 1e-6)])
def test_written_coordinates_are_exact_far_from_zero(tmp_path, ext, atol, shift):
    far = make_cloud(300, shift=shift)
    path = write_cloud(tmp_path / f"far{ext}", far)
    stored = read_fields(path)["xyz"]
    assert stored.dtype == np.float64
    np.testing.assert_allclose(stored, far.world_xyz(), atol=atol, rtol=0)
    back = read_cloud(path)
    np.testing.assert_array_equal(back.origin, shift)
    np.testing.assert_allclose(back.xyz, make_cloud(300).xyz, atol=atol + 1e-6, rtol=0)
    if ext == ".ply":
        assert b"property double x" in path.read_bytes()[:300]


def test_float64_ply_from_another_tool(tmp_path):
    xyz = make_cloud(100).xyz.astype(np.float64) + UTM
    v = np.zeros(100, dtype=[("x", "f8"), ("y", "f8"), ("z", "f8")])
    v["x"], v["y"], v["z"] = xyz.T
    PlyData([PlyElement.describe(v, "vertex")]).write(str(tmp_path / "survey.ply"))
    cloud = read_cloud(tmp_path / "survey.ply")
    np.testing.assert_array_equal(cloud.world_xyz(), xyz)
    assert len(np.unique(cloud.world_xyz()[:, 0])) == 100  # no value collapsed


def test_las_with_a_survey_offset(tmp_path):
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.offsets, header.scales = np.array(UTM), np.array([0.001, 0.001, 0.001])
    las = laspy.LasData(header)
    xyz = np.round(make_cloud(200).xyz.astype(np.float64), 3) + UTM
    las.x, las.y, las.z = xyz.T
    las.write(str(tmp_path / "survey.las"))
    cloud = read_cloud(tmp_path / "survey.las")
    np.testing.assert_allclose(cloud.world_xyz(), xyz, atol=1e-6, rtol=0)
    out = write_cloud(tmp_path / "out.las", cloud)
    np.testing.assert_allclose(read_fields(out)["xyz"], xyz, atol=1e-5, rtol=0)
    # with the input as template, the output keeps its units: the same integers
    out = write_cloud(tmp_path / "kept.laz", cloud, template=tmp_path / "survey.las")
    kept, source = laspy.read(out), laspy.read(tmp_path / "survey.las")
    np.testing.assert_array_equal(kept.header.scales, source.header.scales)
    np.testing.assert_array_equal(kept.header.offsets, source.header.offsets)
    np.testing.assert_array_equal(kept.X, source.X)
    np.testing.assert_array_equal(kept.Y, source.Y)
    np.testing.assert_array_equal(kept.Z, source.Z)


def test_las_template_that_cannot_hold_the_cloud_is_not_used(tmp_path):
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.offsets, header.scales = np.zeros(3), np.full(3, 1e-9)  # +-2.1 m only
    las = laspy.LasData(header)
    las.x, las.y, las.z = np.zeros((3, 1))
    las.write(str(tmp_path / "tiny.las"))
    cloud = make_cloud(20)  # up to 20.5 m
    out = write_cloud(tmp_path / "out.las", cloud, template=tmp_path / "tiny.las")
    assert laspy.read(out).header.scales.tolist() == [1e-5] * 3
    np.testing.assert_allclose(read_fields(out)["xyz"], cloud.xyz, atol=1e-5, rtol=0)
    ply = write_cloud(tmp_path / "out.ply", cloud, template=tmp_path / "tiny.las")  # ignored
    np.testing.assert_array_equal(read_fields(ply)["xyz"], cloud.xyz)


# --- declared sizes -------------------------------------------------------------------------


def npy_bytes(shape, descr="<f8", data=b"\x00" * 48):
    import io

    stream = io.BytesIO()
    np.lib.format.write_array_header_1_0(stream, {"descr": descr, "fortran_order": False,
                                                  "shape": shape})
    return stream.getvalue() + data


def test_npy_declaring_a_huge_shape(tmp_path):
    path = tmp_path / "huge.npy"
    path.write_bytes(npy_bytes((10**11, 3)))
    with pytest.raises(InputError, match=r"huge\.npy: the header declares the array of shape "
                                         r"\(100000000000, 3\) .*2,400,000,000,000 bytes\) "
                                         r"but the file holds 48"):
        read_cloud(path)


@pytest.mark.parametrize("compression", [zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED])
def test_npz_member_declaring_a_huge_shape(tmp_path, compression):
    path = tmp_path / "huge.npz"
    with zipfile.ZipFile(path, "w", compression) as archive:
        archive.writestr("xyz.npy", npy_bytes((10**11, 3)))
    with pytest.raises(InputError, match=r"declares array 'xyz' of shape \(100000000000, 3\)"):
        read_cloud(path)


def test_npy_that_is_not_an_array(tmp_path):
    path = tmp_path / "bad.npy"
    path.write_bytes(b"\x93NUMPY\x09\x00garbage")
    with pytest.raises(InputError, match=r"bad\.npy: the array is not a readable \.npy array"):
        read_cloud(path)


def test_npz_with_an_object_array(tmp_path):
    path = tmp_path / "obj.npz"
    np.savez(path, xyz=np.zeros((2, 3)), meta=np.array([{"a": 1}], dtype=object))
    with pytest.raises(InputError, match=r"array 'meta' holds Python objects"):
        read_cloud(path)


@pytest.mark.parametrize("ext", [".las", ".laz"])
def test_las_declaring_4e9_points(tmp_path, ext):
    path = write_cloud(tmp_path / f"huge{ext}", make_cloud(50))
    data = bytearray(path.read_bytes())
    data[247:255] = struct.pack("<Q", 4 * 10**9)  # LAS 1.4 64-bit point count
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match=r"declares 4000000000 points of \d+ bytes"):
        read_cloud(path)


def test_pcd_declaring_1e11_points(tmp_path):
    path = tmp_path / "huge.pcd"
    path.write_bytes(b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 100000000000\nDATA binary\n"
                     + bytes(24))
    with pytest.raises(InputError, match=r"declares 100000000000 points of 12 bytes"):
        read_cloud(path)


# --- ragged text rows -------------------------------------------------------------------------


@pytest.mark.parametrize(("text", "match"), [
    ("1 2 3 4 5 6\n1 2 3 4\n", r"line 2 has 4 values but line 1 has 6"),
    ("\n1 2 3 10 20 30\n\n1 2 3 4 5\n", r"line 4 has 5 values but line 2 has 6"),
    ("1 2 3\n4 5 6\n7 8\n", r"line 3 has 2 values but line 1 has 3"),
])
def test_ragged_text_rows_name_the_line(tmp_path, text, match):
    path = tmp_path / "room.txt"
    path.write_text(text)
    with pytest.raises(InputError, match=rf"room\.txt: {match}; every row needs the same"):
        read_cloud(path)


def test_nan_in_text_is_not_a_ragged_row(tmp_path):
    path = tmp_path / "room.xyz"
    path.write_text("1 2 3\nnan 5 6\n")
    with pytest.raises(InputError, match="1 points with NaN/inf coordinates"):
        read_cloud(path)
