"""Point-cloud I/O: round trips for every format, files written by other tools and by hand
from the format specs, colour handling, the unit warning and every error path."""

from __future__ import annotations

import logging
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graspkb.decomposition.io import (
    check_metres,
    load_cloud,
    lzf_decompress,
    sample_mesh,
    save_cloud,
)

F32 = 1e-6  # float32 storage: ~1e-7 relative on coordinates below 1 m


@pytest.fixture
def cloud(rng):
    points = rng.uniform(-0.2, 0.2, size=(500, 3))
    colors = rng.integers(0, 256, size=(500, 3)).astype(np.uint8)
    return points, colors


def _pack_rgb(colors):
    c = colors.astype(np.uint32)
    return (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]


def _lzf_literal_only(data: bytes) -> bytes:
    """Valid LZF using only literal runs: a control byte (run length - 1, < 32) + bytes."""
    out = bytearray()
    for start in range(0, len(data), 32):
        chunk = data[start:start + 32]
        out.append(len(chunk) - 1)
        out += chunk
    return bytes(out)


def _lzf_compress(data: bytes) -> bytes:
    """A greedy LZF compressor (liblzf format): literal runs of up to 32 bytes and
    back-references of 3-264 bytes up to 8192 bytes back, found through a 3-byte table."""
    out, literal, last = bytearray(), bytearray(), {}

    def flush():
        for start in range(0, len(literal), 32):
            chunk = literal[start:start + 32]
            out.append(len(chunk) - 1)
            out.extend(chunk)
        literal.clear()

    i = 0
    while i < len(data):
        key = data[i:i + 3]
        ref = last.get(key) if len(key) == 3 else None
        if len(key) == 3:
            last[key] = i
        if ref is None or i - ref > 8192:
            literal.append(data[i])
            i += 1
            continue
        length, longest = 3, min(264, len(data) - i)
        while length < longest and data[ref + length] == data[i + length]:
            length += 1
        flush()
        offset, code = i - ref - 1, length - 2
        if code < 7:
            out.append((code << 5) | (offset >> 8))
        else:
            out += bytes([(7 << 5) | (offset >> 8), code - 7])
        out.append(offset & 0xFF)
        i += length
    flush()
    return bytes(out)


# ------------------------------------------------------------------ round trips


@pytest.mark.parametrize("ext", ["ply", "pcd"])
@pytest.mark.parametrize("ascii", [False, True])
@pytest.mark.parametrize("with_color", [False, True])
def test_save_load_round_trip(tmp_path, cloud, ext, ascii, with_color):
    points, colors = cloud
    path = save_cloud(tmp_path / f"c.{ext}", points, colors if with_color else None,
                      ascii=ascii)
    got, got_colors = load_cloud(path)
    assert got.dtype == np.float64 and got.shape == (500, 3)
    np.testing.assert_allclose(got, points, atol=F32)
    if with_color:
        assert got_colors.dtype == np.uint8
        np.testing.assert_array_equal(got_colors, colors)
    else:
        assert got_colors is None


def test_binary_ply_is_little_endian_float32(tmp_path, cloud):
    points, colors = cloud
    path = save_cloud(tmp_path / "c.ply", points, colors)
    data = path.read_bytes()
    assert b"format binary_little_endian 1.0" in data
    # 500 records of 3 float32 + 3 uchar = 15 bytes after the header.
    assert len(data) - (data.index(b"end_header\n") + len(b"end_header\n")) == 500 * 15


def test_binary_ply_written_by_trimesh(tmp_path, cloud):
    import trimesh

    points, colors = cloud
    rgba = np.hstack([colors, np.full((500, 1), 255, np.uint8)])
    path = tmp_path / "trimesh.ply"
    path.write_bytes(trimesh.PointCloud(points, colors=rgba).export(file_type="ply"))
    got, got_colors = load_cloud(path)
    np.testing.assert_allclose(got, points, atol=F32)
    np.testing.assert_array_equal(got_colors, colors)


def test_big_endian_ply_with_float_rgb_named_r_g_b(tmp_path):
    points = np.array([[0.0, 0.1, 0.2], [0.3, -0.4, 0.5]])
    header = (b"ply\nformat binary_big_endian 1.0\nelement vertex 2\n"
              b"property double x\nproperty double y\nproperty double z\n"
              b"property float r\nproperty float g\nproperty float b\nend_header\n")
    body = np.zeros(2, dtype=[("x", ">f8"), ("y", ">f8"), ("z", ">f8"),
                              ("r", ">f4"), ("g", ">f4"), ("b", ">f4")])
    body["x"], body["y"], body["z"] = points.T
    body["r"] = [1.0, 0.0]
    body["g"] = [0.5, 0.0]
    body["b"] = [0.0, 1.0]
    path = tmp_path / "be.ply"
    path.write_bytes(header + body.tobytes())
    got, colors = load_cloud(path)
    np.testing.assert_array_equal(got, points)  # doubles: exact
    # Floats in [0, 1] map to 0-255: 0.5 * 255 = 127.5 rounds to 128.
    np.testing.assert_array_equal(colors, [[255, 128, 0], [0, 0, 255]])


def test_ascii_ply_points_only_with_extra_property(tmp_path):
    path = tmp_path / "a.ply"
    path.write_text("ply\nformat ascii 1.0\ncomment hand made\nelement vertex 3\n"
                    "property float x\nproperty float y\nproperty float z\n"
                    "property float intensity\nend_header\n"
                    "0 0 0 7\n1 0 0 7\n0 2 0.5 7\n")
    got, colors = load_cloud(path)
    np.testing.assert_array_equal(got, [[0, 0, 0], [1, 0, 0], [0, 2, 0.5]])
    assert colors is None


def test_binary_pcd_written_by_hand_from_the_spec(tmp_path, cloud):
    points, colors = cloud
    # PCD v0.7: ASCII header, then DATA binary = packed little-endian records in FIELDS
    # order; rgb is 0x00RRGGBB stored in 4 bytes declared as a float (PCL convention).
    header = ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
              "FIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
              "WIDTH 500\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 500\nDATA binary\n")
    body = b"".join(struct.pack("<fffI", *p, c) for p, c in
                    zip(points.tolist(), _pack_rgb(colors).tolist(), strict=True))
    path = tmp_path / "hand.pcd"
    path.write_bytes(header.encode() + body)
    got, got_colors = load_cloud(path)
    np.testing.assert_allclose(got, points, atol=F32)
    np.testing.assert_array_equal(got_colors, colors)


def test_binary_compressed_pcd_written_by_hand(tmp_path, cloud):
    points, colors = cloud
    n = len(points)
    # binary_compressed: uint32 compressed size, uint32 raw size, LZF of the fields stored
    # one after another (all x, all y, all z, all rgb).
    raw = (points[:, 0].astype("<f4").tobytes() + points[:, 1].astype("<f4").tobytes()
           + points[:, 2].astype("<f4").tobytes() + _pack_rgb(colors).astype("<u4").tobytes())
    packed = _lzf_literal_only(raw)
    header = ("VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
              f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\n"
              "DATA binary_compressed\n")
    path = tmp_path / "c.pcd"
    path.write_bytes(header.encode() + struct.pack("<II", len(packed), len(raw)) + packed)
    got, got_colors = load_cloud(path)
    np.testing.assert_allclose(got, points, atol=F32)
    np.testing.assert_array_equal(got_colors, colors)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from([b"a", b"b", b"ab", b"xyz", bytes(range(40))]),
                max_size=300).map(b"".join))
def test_lzf_decompresses_what_a_compressor_wrote(data):
    packed = _lzf_compress(data)
    assert lzf_decompress(packed, len(data)) == data


def test_binary_compressed_pcd_with_back_references(tmp_path, rng):
    # Repetitive fields (a flat table, two colours) compress with long back-references.
    n = 3000
    points = np.column_stack([rng.uniform(0, 0.5, (n, 2)).round(3), np.zeros(n)])
    colors = np.where(rng.random((n, 1)) < 0.5, [[200, 30, 30]], [[90, 90, 90]]).astype(np.uint8)
    raw = b"".join(points[:, j].astype("<f4").tobytes() for j in range(3))
    raw += _pack_rgb(colors).astype("<u4").tobytes()
    packed = _lzf_compress(raw)
    assert len(packed) < 0.7 * len(raw)
    header = ("VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
              f"WIDTH {n}\nHEIGHT 1\nPOINTS {n}\nDATA binary_compressed\n")
    path = tmp_path / "c.pcd"
    path.write_bytes(header.encode() + struct.pack("<II", len(packed), len(raw)) + packed)
    got, got_colors = load_cloud(path)
    np.testing.assert_allclose(got, points, atol=F32)
    np.testing.assert_array_equal(got_colors, colors)


def test_lzf_back_references():
    # "abc" literal, then a reference 3 back of length 6 (ctrl = (6-2) << 5, offset-1 = 2).
    assert lzf_decompress(b"\x02abc\x80\x02", 9) == b"abcabcabc"
    # A long reference: length 20 = 2 + 7 + 11 (ctrl top bits 7, extra length byte 11).
    assert lzf_decompress(b"\x00a\xe0\x0b\x00", 21) == b"a" * 21


def test_ascii_pcd_with_packed_float_rgb_and_nan_holes(tmp_path):
    red = np.array([0x00FF0000], dtype=np.uint32).view(np.float32)[0]
    blue = np.array([0x000000FF], dtype=np.uint32).view(np.float32)[0]
    # An organised 2 x 2 cloud with one NaN hole, as a depth sensor writes it.
    body = f"0 0 1 {red:.9e}\nnan nan nan {red:.9e}\n0.1 0 1 {blue:.9e}\n0 0.1 1 {red:.9e}\n"
    path = tmp_path / "org.pcd"
    path.write_text("VERSION .7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\n"
                    "COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\n"
                    "DATA ascii\n" + body)
    got, colors = load_cloud(path)
    np.testing.assert_allclose(got, [[0, 0, 1], [0.1, 0, 1], [0, 0.1, 1]])
    np.testing.assert_array_equal(colors, [[255, 0, 0], [0, 0, 255], [255, 0, 0]])


@pytest.mark.parametrize("ext, sep", [("xyz", " "), ("txt", "\t"), ("csv", ",")])
def test_text_xyz_no_header(tmp_path, ext, sep):
    path = tmp_path / f"c.{ext}"
    path.write_text(f"0{sep}0{sep}0\n0.5{sep}1{sep}-2\n")
    got, colors = load_cloud(path)
    np.testing.assert_array_equal(got, [[0, 0, 0], [0.5, 1, -2]])
    assert colors is None


def test_csv_with_header_and_rgb_columns(tmp_path):
    path = tmp_path / "c.csv"
    path.write_text("x,y,z,red,green,blue\n0,0,0,255,0,10\n1,2,3,0,128,0\n")
    got, colors = load_cloud(path)
    np.testing.assert_array_equal(got, [[0, 0, 0], [1, 2, 3]])
    np.testing.assert_array_equal(colors, [[255, 0, 10], [0, 128, 0]])


def test_txt_six_columns_unit_range_colours(tmp_path):
    path = tmp_path / "c.txt"
    path.write_text("# a comment line\n0 0 0 1.0 0.0 0.2\n1 1 1 0 0.5 1\n")
    _, colors = load_cloud(path)
    np.testing.assert_array_equal(colors, [[255, 0, 51], [0, 128, 255]])


def test_text_header_columns_in_any_order(tmp_path):
    path = tmp_path / "c.csv"
    path.write_text("intensity, z, y, x\n9, 3, 2, 1\n")
    got, colors = load_cloud(path)
    np.testing.assert_array_equal(got, [[1, 2, 3]])
    assert colors is None


def test_npy_and_npz(tmp_path, cloud):
    points, colors = cloud
    np.save(tmp_path / "p.npy", points)
    np.save(tmp_path / "pc.npy", np.hstack([points, colors]))
    np.savez(tmp_path / "pc.npz", points=points, colors=colors)
    np.savez(tmp_path / "single.npz", cloud=points)
    assert load_cloud(tmp_path / "p.npy")[1] is None
    for name in ("pc.npy", "pc.npz"):
        got, got_colors = load_cloud(tmp_path / name)
        np.testing.assert_array_equal(got, points)
        np.testing.assert_array_equal(got_colors, colors)
    np.testing.assert_array_equal(load_cloud(tmp_path / "single.npz")[0], points)


# ------------------------------------------------------------------ meshes


@pytest.mark.parametrize("ext", ["obj", "stl", "off", "glb", "ply"])
def test_mesh_files_are_sampled_on_the_surface(tmp_path, ext):
    import trimesh

    half = np.array([0.05, 0.1, 0.15])
    data = trimesh.creation.box(extents=2 * half).export(file_type=ext)
    path = tmp_path / f"box.{ext}"
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    points, colors = load_cloud(path, n_points=300, seed=1)
    assert points.shape == (300, 3) and colors is None
    # Every sample lies on a face: some coordinate is at +-half, none beyond.
    assert np.all(np.abs(points) <= half + 1e-7)  # STL and GLB store float32
    assert np.all(np.isclose(np.abs(points), half, atol=1e-7).any(axis=1))
    np.testing.assert_array_equal(points, load_cloud(path, n_points=300, seed=1)[0])
    assert not np.array_equal(points, load_cloud(path, n_points=300, seed=2)[0])



def test_an_obj_of_vertices_only_is_read_as_its_points(tmp_path):
    # A point-cloud export to OBJ ("v" lines, no "f"): its vertices, in file order.
    points = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.3]])
    path = tmp_path / "scan.obj"
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in points))
    got, colors = load_cloud(path)
    np.testing.assert_array_equal(got, points)
    assert colors is None
    with pytest.raises(ValueError, match="no faces to sample"):
        sample_mesh(path, 10)
    (tmp_path / "empty.obj").write_text("o nothing\n")
    with pytest.raises(ValueError, match="the mesh is empty"):
        load_cloud(tmp_path / "empty.obj")

def test_sample_mesh_is_area_weighted():
    import trimesh

    # Box 0.1 x 0.2 x 0.3: the two z faces hold 2 * 0.02 / 0.22 = 18.2 % of the area.
    mesh = trimesh.creation.box(extents=(0.1, 0.2, 0.3))
    points = sample_mesh(mesh, 20000, seed=0)
    on_z = np.isclose(np.abs(points[:, 2]), 0.15, atol=1e-9).mean()
    assert on_z == pytest.approx(0.04 / 0.22, abs=0.01)


# ------------------------------------------------------------------ units and scale


def test_millimetre_cloud_warns_with_the_fix(tmp_path, cloud, caplog):
    points, _ = cloud
    path = save_cloud(tmp_path / "mm.ply", points * 1000.0)
    with caplog.at_level(logging.WARNING, logger="graspkb.decomposition.io"):
        load_cloud(path)
    assert "millimetres" in caplog.text and "--scale 0.001" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="graspkb.decomposition.io"):
        got, _ = load_cloud(path, scale=0.001)
    assert caplog.text == ""
    np.testing.assert_allclose(got, points, atol=1e-5)


def test_metre_cloud_does_not_warn(tmp_path, cloud, caplog):
    path = save_cloud(tmp_path / "m.ply", cloud[0])
    with caplog.at_level(logging.WARNING, logger="graspkb.decomposition.io"):
        load_cloud(path)
    assert caplog.text == ""


def test_check_metres_refuses_millimetres_and_whole_scenes(cloud):
    points, _ = cloud
    span = float(np.ptp(points, axis=0).max())
    assert check_metres(points) == pytest.approx(span, rel=0.05)
    # 0.4 m in millimetres is 400 "m"; a NaN row does not hide it
    mm = np.vstack([points * 1000.0, [np.nan, 0.0, 0.0]])
    with pytest.raises(ValueError, match=r"^the cloud spans 3\d\d(\.\d+)? m, more than 3 m: in "
                                         r"millimetres, scale it by 0.001 \(--scale 0.001\); a "
                                         r"whole scene, crop it to the object \(graspkb "
                                         r"clean\)$"):
        check_metres(mm[::-1])
    assert check_metres(np.array([[0.0, 0, 0], [3.0, 0, 0]])) == 3.0  # 3 m itself passes
    with pytest.raises(ValueError, match="spans 3.001 m"):
        check_metres(np.array([[0.0, 0, 0], [3.001, 0, 0]]))
    with pytest.raises(ValueError, match=r"points must have shape \(n, 3\), got \(4, 2\)"):
        check_metres(np.zeros((4, 2)))


# ------------------------------------------------------------------ errors


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found: .*nope.ply"):
        load_cloud(tmp_path / "nope.ply")


def test_unknown_extension(tmp_path):
    path = tmp_path / "c.las"
    path.write_text("x")
    with pytest.raises(ValueError, match=r"unknown point cloud extension '\.las'; "
                                         r"supported: \.ply, \.pcd"):
        load_cloud(path)


@pytest.mark.parametrize("text, match", [
    ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "no 'end_header'"),
    ("ply\nformat ascii 1.0\nelement vertex 1\nproperty flt x\nend_header\n0\n",
     "malformed PLY header, line 4"),
    ("ply\nformat binary_middle_endian 1.0\nend_header\n", "unknown format"),
    ("ply\nelement vertex 1\nproperty float x\nend_header\n0\n", "no 'format' line"),
    ("PLX\n", "not a PLY file"),
    ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
     "end_header\n0 0\n", "lacks properties"),
])
def test_malformed_ply_header(tmp_path, text, match):
    path = tmp_path / "bad.ply"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_cloud(path)


def test_truncated_binary_ply(tmp_path, cloud):
    path = save_cloud(tmp_path / "c.ply", cloud[0])
    path.write_bytes(path.read_bytes()[:-30])  # 2.5 of the 12-byte records cut
    with pytest.raises(ValueError, match="header/body mismatch: the header declares 500 "
                                         "vertices but the body holds 497"):
        load_cloud(path)


def test_binary_ply_with_more_data_than_declared(tmp_path, cloud):
    path = save_cloud(tmp_path / "c.ply", cloud[0])
    path.write_bytes(path.read_bytes() + bytes(12 * 4))
    with pytest.raises(ValueError, match="declares 500 vertices but the body holds 504"):
        load_cloud(path)


def test_ascii_ply_count_mismatch(tmp_path):
    path = tmp_path / "c.ply"
    path.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                    "property float y\nproperty float z\nend_header\n0 0 0\n1 1 1\n")
    with pytest.raises(ValueError, match="declares 3 vertices but the body holds 2"):
        load_cloud(path)


def test_pcd_count_mismatch_and_malformed_header(tmp_path, cloud):
    path = save_cloud(tmp_path / "c.pcd", cloud[0])
    path.write_bytes(path.read_bytes()[:-16])
    with pytest.raises(ValueError, match="POINTS = 500 but the binary body holds 498"):
        load_cloud(path)
    path.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\n")
    with pytest.raises(ValueError, match="truncated PCD header: no 'DATA' line"):
        load_cloud(path)
    path.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\n"
                    "DATA ascii\n0 0 0\n")
    with pytest.raises(ValueError, match="FIELDS, SIZE, TYPE and COUNT have different"):
        load_cloud(path)
    path.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 2\n"
                    "DATA ascii\n0 0 0\n")
    with pytest.raises(ValueError, match="POINTS = 2 but the body holds 1 lines"):
        load_cloud(path)


def test_corrupt_lzf(tmp_path):
    with pytest.raises(ValueError, match="back-reference outside the output"):
        lzf_decompress(b"\x00a\x80\x05", 4)
    with pytest.raises(ValueError, match="3 bytes decompressed, expected 5"):
        lzf_decompress(b"\x02abc", 5)


def test_empty_cloud(tmp_path):
    path = tmp_path / "empty.ply"
    path.write_text("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                    "property float y\nproperty float z\nend_header\n")
    with pytest.raises(ValueError, match="empty.ply: the cloud is empty"):
        load_cloud(path)
    text = tmp_path / "empty.xyz"
    text.write_text("# nothing\n")
    with pytest.raises(ValueError, match="the cloud is empty"):
        load_cloud(text)


def test_all_points_nonfinite(tmp_path):
    np.save(tmp_path / "nan.npy", np.full((4, 3), np.nan))
    with pytest.raises(ValueError, match="all 4 points are non-finite"):
        load_cloud(tmp_path / "nan.npy")
    with pytest.raises(ValueError, match="all 4 points are non-finite"):
        load_cloud(tmp_path / "nan.npy", drop_nonfinite=False)


def test_nonfinite_rows_kept_on_request_and_the_unit_check_skips_them(tmp_path, caplog):
    # 8 rows, every 4th NaN: dropped by default, kept (for the caller to count) on request;
    # the millimetre warning reads the finite rows only (NaN would silence it).
    points = np.arange(24, dtype=float).reshape(8, 3) * 100.0  # row k: 100 (3k, 3k+1, 3k+2)
    points[::4] = np.nan
    np.save(tmp_path / "holes.npy", points)
    assert len(load_cloud(tmp_path / "holes.npy")[0]) == 6
    with caplog.at_level(logging.WARNING, logger="graspkb.decomposition.io"):
        kept, _ = load_cloud(tmp_path / "holes.npy", drop_nonfinite=False, scale=10.0)
    assert kept.shape == (8, 3) and np.isnan(kept[::4]).all()
    np.testing.assert_allclose(kept[1], [3000.0, 4000.0, 5000.0])
    assert "cloud extent 1.8e+04 exceeds 3 m" in caplog.text  # rows 1..7: (2100 - 300) x 10


def test_bad_arrays_and_text(tmp_path):
    np.save(tmp_path / "bad.npy", np.zeros((5, 4)))
    with pytest.raises(ValueError, match=r"shape \(n, 3\) or \(n, 6\), got \(5, 4\)"):
        load_cloud(tmp_path / "bad.npy")
    (tmp_path / "two.xyz").write_text("1 2\n3 4\n")
    with pytest.raises(ValueError, match="needs at least 3 columns"):
        load_cloud(tmp_path / "two.xyz")
    (tmp_path / "ragged.xyz").write_text("1 2 3\n3 4\n")
    with pytest.raises(ValueError, match="malformed text cloud"):
        load_cloud(tmp_path / "ragged.xyz")


def test_bad_parameters(tmp_path, cloud):
    path = save_cloud(tmp_path / "c.ply", cloud[0])
    with pytest.raises(ValueError, match="scale must be a positive number"):
        load_cloud(path, scale=-1.0)
    with pytest.raises(ValueError, match="n_points must be a positive integer"):
        sample_mesh(tmp_path / "c.ply", 0)


def test_save_cloud_validation(tmp_path, cloud):
    points, colors = cloud
    with pytest.raises(ValueError, match=r"writes \.ply or \.pcd, got '\.xyz'"):
        save_cloud(tmp_path / "c.xyz", points)
    with pytest.raises(ValueError, match=r"points must have shape \(n, 3\), got \(500, 2\)"):
        save_cloud(tmp_path / "c.ply", points[:, :2])
    with pytest.raises(ValueError, match=r"colors must have shape \(500, 3\)"):
        save_cloud(tmp_path / "c.ply", points, colors[:10])
    with pytest.raises(ValueError, match="points must be finite"):
        save_cloud(tmp_path / "c.ply", np.full((2, 3), np.inf))
    with pytest.raises(ValueError, match="colour values must be 0-255"):
        save_cloud(tmp_path / "c.ply", points[:1], [[300.5, 0, 0]])


def test_binary_ply_vertices_after_another_element(tmp_path):
    # A fixed-size element before the vertices must be skipped by its byte size.
    header = (b"ply\nformat binary_little_endian 1.0\nelement camera 2\nproperty float fx\n"
              b"property uchar id\nelement vertex 2\nproperty float x\nproperty float y\n"
              b"property float z\nelement face 0\nproperty list uchar int vertex_indices\n"
              b"end_header\n")
    camera = np.zeros(2, dtype=[("fx", "<f4"), ("id", "u1")]).tobytes()
    vertices = np.array([[1, 2, 3], [4, 5, 6]], dtype="<f4").tobytes()
    path = tmp_path / "cam.ply"
    path.write_bytes(header + camera + vertices)
    got, _ = load_cloud(path)
    np.testing.assert_array_equal(got, [[1, 2, 3], [4, 5, 6]])


def test_ply_with_faces_is_a_mesh(tmp_path):
    path = tmp_path / "tri.ply"
    path.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                    "property float y\nproperty float z\nelement face 1\n"
                    "property list uchar int vertex_indices\nend_header\n"
                    "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    points, _ = load_cloud(path, n_points=200, seed=0)
    assert points.shape == (200, 3)
    # All samples inside the triangle x, y >= 0, x + y <= 1, z = 0.
    assert np.all(points[:, :2] >= -1e-12) and np.all(points[:, :2].sum(axis=1) <= 1 + 1e-12)
    np.testing.assert_allclose(points[:, 2], 0.0, atol=1e-12)
