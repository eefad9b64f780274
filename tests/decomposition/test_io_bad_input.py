"""Point-cloud I/O against bad input (issue 23): damaged, truncated and hostile files are
refused in one line that names the file, before any large allocation, and never echo the
file's words; writers replace a file whole or not at all."""

from __future__ import annotations

import logging
import struct

import numpy as np
import pytest

from graspkb.decomposition.io import load_cloud, lzf_decompress, save_cloud

F32 = 1e-6  # float32 storage: ~1e-7 relative on coordinates below 1 m


# ------------------------------------------------------------------ damaged and hostile files
#
# Each defect class of issue 23: a traceback, a memory bomb, a silently wrong load, a bad
# message, a writer that leaves half a file. Every refusal is one line naming the file.

XYZ_HEADER = ("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\n"
              "HEIGHT 1\nPOINTS {n}\nDATA {mode}\n")


def _refused(path, match, **kwargs):
    with pytest.raises(ValueError, match=match) as info:
        load_cloud(path, **kwargs)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    return message


def _npz_bytes(tmp_path, **arrays):
    np.savez_compressed(tmp_path / "tmp.npz", **arrays)
    return (tmp_path / "tmp.npz").read_bytes()


@pytest.mark.parametrize("name, data, match", [
    ("empty.npy", b"", r"empty.npy: not a valid \.npy or \.npz file \(it starts with neither"),
    ("empty.npz", b"", r"empty.npz: not a valid \.npy or \.npz file"),
    ("magic.npy", b"\x93NUMPY", r"magic.npy: the file is not a valid \.npy file \(its header "
                                r"cannot be read\)"),
])
def test_empty_numpy_files_are_refused(tmp_path, name, data, match):
    (tmp_path / name).write_bytes(data)
    _refused(tmp_path / name, match)


def test_truncated_npy_is_refused_before_reading_its_body(tmp_path):
    np.save(tmp_path / "c.npy", np.zeros((10, 3)))
    data = (tmp_path / "c.npy").read_bytes()
    (tmp_path / "c.npy").write_bytes(data[:-20])
    _refused(tmp_path / "c.npy", r"c.npy: the file is truncated or damaged: its header "
                                 r"declares 240 bytes of data but it holds 220$")
    # A header claiming 10^12 points in a small file: refused, nothing allocated.
    (tmp_path / "huge.npy").write_bytes(data.replace(b"(10, 3)", b"(1000000000000, 3)"))
    _refused(tmp_path / "huge.npy", r"declares 24000000000000 bytes of data but it holds "
                                    r"\d+$")


def test_truncated_and_damaged_npz_are_refused(tmp_path, cloud):
    data = _npz_bytes(tmp_path, points=cloud[0])
    (tmp_path / "cut.npz").write_bytes(data[:len(data) // 2])  # zipfile.BadZipFile
    _refused(tmp_path / "cut.npz", r"cut.npz: not a valid \.npz file \(a damaged or truncated "
                                   r"zip archive\)$")
    local = data.index(b"points.npy") + len(b"points.npy")  # the deflate stream follows
    damaged = bytearray(data)
    damaged[local + 200:local + 220] = b"\xff" * 20  # zlib.error or a checksum mismatch
    (tmp_path / "bad.npz").write_bytes(bytes(damaged))
    _refused(tmp_path / "bad.npz", r"bad.npz: (not a valid \.npz file|its points array is not "
                                   r"a valid \.npy)")


def test_npz_member_expanding_past_the_budget_is_refused(tmp_path):
    # 16.8 MB of zeros deflate to ~16 kB: more than 64 x the file (+ 1 MiB) it came in.
    data = _npz_bytes(tmp_path, points=np.zeros((700_000, 3)))
    assert len(data) < 40_000
    (tmp_path / "bomb.npz").write_bytes(data)
    _refused(tmp_path / "bomb.npz", r"bomb.npz: corrupt file: its points array would need "
                                    r"16800128 bytes, more than 64 times the file's \d+$")


@pytest.mark.parametrize("array, match", [
    (np.ones((5, 3), dtype=bool), "holds bool values, not numbers"),
    (np.zeros((5, 3), dtype="datetime64[s]"), r"holds datetime64\[s\] values, not numbers"),
    (np.ones((5, 3), dtype=complex), "holds complex128 values, not numbers"),
    (np.zeros((5, 3), dtype=[("x", "f8")]), "is a structured array without numeric x, y, z"),
    (np.zeros(5, dtype=[("x", "f8"), ("y", "f8")]), "is a structured array without numeric"),
    (np.array(["a", "b", "c"] * 2).reshape(2, 3), "holds str32 values, not numbers"),
])
def test_npy_of_non_numbers_is_refused(tmp_path, array, match):
    np.save(tmp_path / "c.npy", array)
    _refused(tmp_path / "c.npy", "c.npy: the file " + match)


def test_npy_record_array_with_xyz_and_colour_fields_is_read_by_name(tmp_path):
    record = np.zeros(2, dtype=[("intensity", "f4"), ("z", "f8"), ("y", "f8"), ("x", "f8"),
                                ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    record["x"], record["y"], record["z"] = [1, 4], [2, 5], [3, 6]
    record["red"], record["blue"] = [255, 0], [0, 7]
    np.save(tmp_path / "r.npy", record)
    points, colors = load_cloud(tmp_path / "r.npy")
    np.testing.assert_array_equal(points, [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_array_equal(colors, [[255, 0, 0], [0, 0, 7]])


def test_npy_never_unpickles_and_says_so(tmp_path, rng):
    np.save(tmp_path / "o.npy", np.array([[1, 2, 3]], dtype=object), allow_pickle=True)
    message = _refused(tmp_path / "o.npy", "holds Python objects .pickled data., which "
                                           "graspkb never loads")
    assert "allow_pickle" not in message
    (tmp_path / "r.npy").write_bytes(rng.integers(0, 256, 300).astype(np.uint8).tobytes())
    message = _refused(tmp_path / "r.npy", r"r.npy: not a valid \.npy or \.npz file")
    assert "pickle" not in message.replace(str(tmp_path), "")


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
def test_ply_face_on_a_missing_vertex(tmp_path, fmt):
    header = (f"ply\nformat {fmt} 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
              "end_header\n").encode()
    if fmt == "ascii":
        body = b"0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"
    else:
        body = np.eye(3, dtype="<f4").tobytes() + struct.pack("<B3i", 3, 0, 1, 7)
    (tmp_path / "m.ply").write_bytes(header + body)
    _refused(tmp_path / "m.ply", r"m.ply: face 1 refers to a vertex the file does not have "
                                 r"\(it has 3 vertices\)$")


def test_obj_vertex_with_two_numbers(tmp_path):
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n")
    _refused(tmp_path / "m.obj", r"m.obj: line 2 has 2 numbers, expected 3 \(v x y z\)$")
    (tmp_path / "f.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n")
    _refused(tmp_path / "f.obj", r"f.obj: line 4: a face refers to a vertex the file does not "
                                 r"have \(it has 3 vertices\)$")


@pytest.mark.parametrize("counts, match", [
    ("0 0 0", "COUNT must be a positive integer"),
    ("2 2 2", r"PCD field x has COUNT 2; x, y, z and rgb hold one value per point"),
    ("1 3 1", r"PCD field y has COUNT 3"),
])
def test_pcd_counts_of_xyz_are_one(tmp_path, counts, match):
    header = XYZ_HEADER.format(n=1, mode="binary").replace("COUNT 1 1 1", f"COUNT {counts}")
    (tmp_path / "c.pcd").write_bytes(header.encode() + np.arange(6, dtype="<f4").tobytes())
    _refused(tmp_path / "c.pcd", match)


@pytest.mark.parametrize("mode", ["ascii", "binary", "binary_compressed"])
def test_pcd_with_a_multi_value_field_reads_xyz_right(tmp_path, mode, lzf_compress):
    # x y z, then a 3-value normal and rgb: COUNT 1 1 1 3 1, as PCL writes PointNormal-ish.
    points = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]], dtype="<f4")
    normals = np.array([[9, 9, 9], [8, 8, 8]], dtype="<f4")
    rgb = np.array([0xFF0000, 0x0000FF], dtype="<u4")
    header = ("VERSION 0.7\nFIELDS x y z normal rgb\nSIZE 4 4 4 4 4\nTYPE F F F F U\n"
              f"COUNT 1 1 1 3 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA {mode}\n").encode()
    if mode == "ascii":
        body = b"".join(f"{p[0]} {p[1]} {p[2]} {n[0]} {n[1]} {n[2]} {c}\n".encode()
                        for p, n, c in zip(points.tolist(), normals.tolist(), rgb.tolist(),
                                           strict=True))
    elif mode == "binary":
        body = b"".join(p.tobytes() + n.tobytes() + c.tobytes()
                        for p, n, c in zip(points, normals, rgb, strict=True))
    else:  # fields one after another
        raw = b"".join(points[:, j].tobytes() for j in range(3)) + normals.tobytes() \
            + rgb.tobytes()
        packed = lzf_compress(raw)
        body = struct.pack("<II", len(packed), len(raw)) + packed
    (tmp_path / "n.pcd").write_bytes(header + body)
    got, colors = load_cloud(tmp_path / "n.pcd")
    np.testing.assert_allclose(got, points, atol=F32)
    np.testing.assert_array_equal(colors, [[255, 0, 0], [0, 0, 255]])


def test_compressed_pcd_claiming_4_gib_is_refused_without_allocating(tmp_path):
    import tracemalloc

    # 149 bytes claiming 2^28 - 1 points of 16 bytes (4 GiB) from 7 bytes of LZF.
    n = 2 ** 28 - 1
    header = XYZ_HEADER.format(n=n, mode="binary_compressed").replace(
        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1",
        "FIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1")
    data = header.encode() + struct.pack("<II", 7, 16 * n) + b"\x00a\xe0\xff\x00\x00a"
    (tmp_path / "bomb.pcd").write_bytes(data)
    tracemalloc.start()
    try:
        _refused(tmp_path / "bomb.pcd", r"bomb.pcd: corrupt LZF data: 7 bytes cannot "
                                        r"decompress to 4294967280 \(LZF expands at most "
                                        r"88-fold\)$")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1 << 20  # well under a megabyte, not 4 GiB
    # 88 = 264 / 3: the longest back-reference, 3 bytes, writes 264.
    assert lzf_decompress(b"\x00a\xe0\xff\x00", 265) == b"a" * 265
    with pytest.raises(ValueError, match="5 bytes cannot decompress to 441"):
        lzf_decompress(b"\x00a\xe0\xff\x00", 441)


@pytest.mark.parametrize("name, text, match", [
    ("v.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\n"
              "property float x\nproperty float y\nproperty float z\nend_header\n" + "x" * 24,
     r"declares 1000000000000 vertices but the body holds 2 \(12 bytes each\)"),
    ("p.pcd", XYZ_HEADER.format(n=10 ** 15, mode="binary") + "x" * 24,
     r"POINTS = 1000000000000000 but the binary body holds 2 points of 12 bytes"),
    ("a.pcd", XYZ_HEADER.format(n=10 ** 15, mode="ascii") + "0 0 0\n",
     r"POINTS = 1000000000000000 but the body holds 1 lines"),
    ("c.pcd", XYZ_HEADER.format(n=1, mode="ascii").replace("COUNT 1 1 1", "COUNT 1 1 1")
     .replace("FIELDS x y z", "FIELDS x y z h").replace("SIZE 4 4 4", "SIZE 4 4 4 8")
     .replace("TYPE F F F", "TYPE F F F F").replace("COUNT 1 1 1", "COUNT 1 1 1 200000"),
     r"a point of 1600012 bytes \(SIZE x COUNT\) is no point record"),
    ("o.off", "OFF\n1000000000 1000000000 0\n0 0 0\n",
     r"declares 1000000000 vertices and 1000000000 faces but the file has 1 more lines"),
    ("s.stl", "\0" * 80 + "\xff\xff\xff\x7f" + "\0" * 50,
     r"not an STL file: .*its header says 2147483647 triangles"),
])
def test_declared_sizes_beyond_the_file_are_refused_before_reading(tmp_path, name, text,
                                                                   match):
    (tmp_path / name).write_bytes(text.encode("latin-1"))
    _refused(tmp_path / name, match)


def test_a_header_without_its_end_is_not_read_past_a_mebibyte(tmp_path):
    (tmp_path / "long.ply").write_bytes(b"ply\n" + b"comment " + b"a" * (3 << 20))
    _refused(tmp_path / "long.ply", r"long.ply: malformed PLY header: no 'end_header' line: "
                                    r"no end within the first 1048576 bytes")


def test_memory_error_is_one_line(tmp_path, cloud, monkeypatch):
    path = save_cloud(tmp_path / "c.ply", cloud[0])

    def no_memory(*args, **kwargs):
        raise MemoryError

    from graspkb.decomposition.io import ply

    monkeypatch.setattr(ply, "read_records", no_memory)  # the body's allocation fails
    _refused(path, r"c.ply: too large to load into this machine's memory \(6\d\d\d bytes\); "
                   r"crop or subsample it first$")


def test_garbage_obj_and_stl_are_not_blamed_on_a_dependency(tmp_path, rng):
    garbage = rng.integers(0, 256, 400).astype(np.uint8).tobytes().replace(b"\n", b" ")
    (tmp_path / "g.obj").write_bytes(garbage)
    message = _refused(tmp_path / "g.obj", r"g.obj: the mesh is empty \(no vertices\): an "
                                           r"empty export, or not a mesh file at all$")
    assert "module" not in message
    (tmp_path / "g.stl").write_bytes(garbage)
    _refused(tmp_path / "g.stl", r"g.stl: not an STL file: it does not start with 'solid'")
    (tmp_path / "g.glb").write_bytes(b"glTF\x02\x00\x00\x00\x1c\x00\x00\x00" + bytes(16))
    _refused(tmp_path / "g.glb", r"g.glb: could not read the GLB mesh \([A-Za-z]+\); check "
                                 r"the export$")


PLY_XYZ = "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n"


@pytest.mark.parametrize("name, text, match", [
    ("k.ply", f"ply\nformat ascii 1.0\nSECRET 1\n{PLY_XYZ}end_header\n0 0 0\n",
     r"line 3: unknown keyword \(format, element, property, comment\)$"),
    ("t.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty SECRET x\nend_header\n",
     r"line 4: unknown property type"),
    ("f.ply", f"ply\nformat SECRET 1.0\n{PLY_XYZ}end_header\n", r"line 2: unknown format"),
    ("b.ply", f"ply\nformat ascii 1.0\n{PLY_XYZ}end_header\n0 SECRET 0\n",
     r"line 8: value 2 is not a number$"),  # the first line after end_header
    ("n.ply", f"ply\nformat ascii 1.0\n{PLY_XYZ}end_header\n0 0\n",
     r"line 8 has 2 values, expected 3$"),
    ("k.pcd", "VERSION 0.7\nSECRET x\nDATA ascii\n", r"line 2: unknown keyword"),
    ("t.pcd", XYZ_HEADER.format(n=1, mode="ascii").replace("TYPE F F F", "TYPE F SECRET F"),
     r"field 2 has an unsupported TYPE/SIZE"),
    ("d.pcd", XYZ_HEADER.format(n=1, mode="SECRET"), r"unknown PCD DATA type"),
    ("w.pcd", XYZ_HEADER.format(n=1, mode="ascii").replace("WIDTH 1", "WIDTH SECRET"),
     r"WIDTH must be a non-negative integer$"),
    ("r.pcd", XYZ_HEADER.format(n=1, mode="ascii").replace("FIELDS x y z", "FIELDS x x z"),
     r"field 2 repeats a name$"),
    ("v.pcd", XYZ_HEADER.format(n=1, mode="ascii") + "0 SECRET 0\n",
     r"line 10: value 2 is not a number$"),
    ("h.csv", "SECRET,b,c\n1,2,3\n", r"the header line names no x, y and z columns$"),
    ("v.csv", "x,y,z\n1,2,3\n1,SECRET,3\n", r"line 3: value 2 is not a number$"),
    ("m.obj", "v 0 SECRET 0\n", r"line 1: a vertex coordinate is not a number$"),
    ("i.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 SECRET 3\n",
     r"line 4: a face's vertex index is not an integer$"),
    ("i.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 SECRET 2\n",
     r"line 6: a face's vertex index is not an integer$"),
    ("k.stl", "solid x\nSECRET\nendsolid\n", r"line 2: unknown keyword in an ASCII STL$"),
])
def test_messages_never_repeat_the_files_words(tmp_path, name, text, match):
    (tmp_path / name).write_text(text)
    message = _refused(tmp_path / name, match)
    assert "SECRET" not in message


def test_npz_names_its_arrays_by_count_not_by_name(tmp_path):
    (tmp_path / "m.npz").write_bytes(_npz_bytes(tmp_path, SECRET=np.zeros((2, 3)),
                                                other=np.zeros((2, 3))))
    message = _refused(tmp_path / "m.npz", r"m.npz: the .npz holds 2 arrays and none named "
                                           r"'points'; save the cloud as points=")
    assert "SECRET" not in message


# ------------------------------------------------------------------ meshes parsed here


def test_obj_quads_negative_indices_and_slashes(tmp_path):
    # A unit square as one quad (negative indices, v/vt/vn refs) and a triangle far away
    # with a quarter of its area... the square (area 1) and the triangle (area 0.5) at z=1.
    path = tmp_path / "q.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
                    "f -4/1/1 -3/1/1 -2/1/1 -1/1/1\n"
                    "v 0 0 1\nv 1 0 1\nv 0 1 1\nf 5//1 6//1 7//1\n")
    points, colors = load_cloud(path, n_points=6000, seed=0)
    assert colors is None and points.shape == (6000, 3)
    assert set(np.unique(points[:, 2])) == {0.0, 1.0}
    assert np.mean(points[:, 2] == 0.0) == pytest.approx(1 / 1.5, abs=0.02)
    top = points[points[:, 2] == 1.0]
    assert np.all(top[:, 0] + top[:, 1] <= 1 + 1e-12)


def test_off_polygons_and_ascii_stl(tmp_path):
    (tmp_path / "sq.off").write_text("OFF\n# a square\n4 1 0\n0 0 0\n2 0 0\n2 2 0\n0 2 0\n"
                                     "4 0 1 2 3 255 0 0\n")
    points, _ = load_cloud(tmp_path / "sq.off", n_points=500)
    assert np.all((points[:, :2] >= 0) & (points[:, :2] <= 2)) and np.all(points[:, 2] == 0)
    assert points[:, 0].mean() == pytest.approx(1.0, abs=0.1)  # the whole square, not half
    (tmp_path / "t.stl").write_text("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"
                                    "vertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
                                    "endsolid t\n")
    points, _ = load_cloud(tmp_path / "t.stl", n_points=200)
    assert np.all(points[:, :2].sum(axis=1) <= 1 + 1e-12) and np.all(points[:, 2] == 0)
    (tmp_path / "open.stl").write_text("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n")
    _refused(tmp_path / "open.stl", r"open.stl: truncated ASCII STL: a facet is not closed$")


def test_binary_ply_mesh_with_mixed_polygons_and_a_face_colour(tmp_path):
    # A triangle and a quad (lengths differ: the record walk) with a uchar per face.
    header = (b"ply\nformat binary_big_endian 1.0\nelement vertex 5\nproperty double x\n"
              b"property double y\nproperty double z\nelement face 2\n"
              b"property list uchar uint vertex_indices\nproperty uchar shade\nend_header\n")
    vertices = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [3, 3, 3]], ">f8")
    faces = struct.pack(">B3IB", 3, 0, 1, 4, 9) + struct.pack(">B4IB", 4, 0, 1, 2, 3, 9)
    (tmp_path / "m.ply").write_bytes(header + vertices.tobytes() + faces)
    points, colors = load_cloud(tmp_path / "m.ply", n_points=3000, seed=0)
    assert colors is None and points.shape == (3000, 3)
    on_square = np.all(np.isclose(points[:, 2], 0.0), axis=0)
    # The quad (area 1) beside the slanted triangle (0, 0, 0)-(1, 0, 0)-(3, 3, 3).
    tri_area = 0.5 * np.linalg.norm(np.cross([1, 0, 0], [3, 3, 3]))
    share = np.mean(np.isclose(points[:, 2], 0.0) & (points[:, 1] > 1e-9))
    assert not on_square and share == pytest.approx(1 / (1 + tri_area), abs=0.03)


# ------------------------------------------------------------------ writers


@pytest.mark.parametrize("ext", ["ply", "pcd"])
def test_a_write_failing_midway_keeps_the_old_file(tmp_path, cloud, monkeypatch, ext):
    path = save_cloud(tmp_path / f"c.{ext}", cloud[0])
    before = path.read_bytes()

    def fail(*args, **kwargs):  # the body fails after the header was written
        raise RuntimeError("serialisation failed")

    monkeypatch.setattr(np, "savetxt", fail)
    with pytest.raises(RuntimeError, match="serialisation failed"):
        save_cloud(path, cloud[0][:10], ascii=True)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"c.{ext}"]  # no temporary left


def test_a_full_device_is_an_oserror_naming_the_destination(tmp_path, cloud):
    import os

    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this system")
    link = tmp_path / "out.ply"
    link.symlink_to("/dev/full")
    with pytest.raises(OSError, match="No space left on device") as info:
        save_cloud(link, cloud[0])
    assert info.value.filename == str(link)


def test_save_replaces_a_file_whole(tmp_path, cloud):
    path = save_cloud(tmp_path / "c.ply", cloud[0])
    save_cloud(path, cloud[0][:7])
    assert len(load_cloud(path)[0]) == 7
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.ply"]


@pytest.mark.parametrize("command", [["info"], ["clean", "-o", "OUT"], ["decompose"],
                                     ["query"]])
def test_the_cli_prints_one_line_and_exits_2(tmp_path, capsys, command):
    from graspkb.synthesis.cli import main

    path = tmp_path / "c.pcd"
    header = XYZ_HEADER.format(n=1, mode="binary").replace("COUNT 1 1 1", "COUNT 2 2 2")
    path.write_bytes(header.encode() + np.arange(6, dtype="<f4").tobytes())
    argv = [command[0], str(path)] + [str(tmp_path / "o.ply") if a == "OUT" else a
                                      for a in command[1:]]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(f"graspkb: error: {path}: PCD field x has COUNT 2")


def test_obj_and_off_fast_paths_read_what_the_line_parsers_read(tmp_path):
    import trimesh

    from graspkb.decomposition.io import meshes

    mesh = trimesh.creation.icosphere(subdivisions=2)
    obj = mesh.export(file_type="obj").encode()
    off = mesh.export(file_type="off").encode()
    assert meshes._obj_mesh_fast(obj) is not None and meshes._off_mesh_fast(off) is not None
    # A leading blank on a vertex line / a comment line sends each to the line parser.
    slow_obj = obj.replace(b"\nv ", b"\n v ", 1)
    slow_off = off.replace(b"OFF\n", b"OFF\n# slow\n", 1)
    assert meshes._obj_mesh_fast(slow_obj) is None and meshes._off_mesh_fast(slow_off) is None
    for name, fast, slow in (("m.obj", obj, slow_obj), ("m.off", off, slow_off)):
        (tmp_path / f"fast_{name}").write_bytes(fast)
        (tmp_path / f"slow_{name}").write_bytes(slow)
        a = load_cloud(tmp_path / f"fast_{name}", n_points=500, seed=3)[0]
        b = load_cloud(tmp_path / f"slow_{name}", n_points=500, seed=3)[0]
        np.testing.assert_array_equal(a, b)
        np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0, atol=0.05)  # on the sphere


@pytest.mark.filterwarnings("error")
def test_coordinates_near_the_float64_limit_load_without_numpy_warnings(tmp_path, caplog):
    points = np.array([[1e308, 1e308, 1e308], [-1e308, -1e308, -1e308]])
    np.save(tmp_path / "big.npy", points)
    with caplog.at_level(logging.WARNING, logger="graspkb.decomposition.io"):
        got, _ = load_cloud(tmp_path / "big.npy")
    np.testing.assert_array_equal(got, points)
    assert "cloud extent inf exceeds 3 m" in caplog.text
    # A damaged PLY vertex holding a signalling NaN: dropped like any NaN, silently.
    body = np.array([[0.0, 0.0, 0.0], [0.1, 0.2, 0.3]], dtype="<f4")
    body.view("<u4")[0, 0] = 0x7F800001  # a signalling NaN
    path = save_cloud(tmp_path / "s.ply", [[0.0, 0.0, 0.0], [0.1, 0.2, 0.3]])
    data = path.read_bytes()
    path.write_bytes(data[:len(data) - body.nbytes] + body.tobytes())
    np.testing.assert_allclose(load_cloud(path)[0], [[0.1, 0.2, 0.3]], atol=F32)
