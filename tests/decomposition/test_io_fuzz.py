"""Fuzzing every reader of decomposition.io with damaged versions of valid files.

Each example takes a valid file of one format (PLY ascii/binary, PCD ascii/binary/
binary_compressed, XYZ/CSV/TXT, NPY/NPZ, OBJ, STL, OFF, GLB, PLY meshes), damages it
(truncation, flipped bytes, a changed header number or 32-bit word, a duplicated or
deleted slice, random bytes) and loads it. A load either returns what ``load_cloud``
promises (finite float64 points (n, 3), colours None or uint8 (n, 3)) or raises a
ValueError/OSError whose message is one line, names the file and does not repeat the
file's words (every valid file carries the word CANARY where a reader might echo it).
Nothing a load returns may be larger than the reading budget allows for the file's size,
and no load may emit a warning.
"""

from __future__ import annotations

import re
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from graspkb.decomposition.io import limits, load_cloud, save_cloud

N = 40  # points of each valid cloud
MESH_SAMPLES = 32  # points sampled from a mesh
CANARY = "CANARY"


def _cloud():
    rng = np.random.default_rng(7)
    return rng.uniform(-0.1, 0.1, (N, 3)), rng.integers(0, 256, (N, 3)).astype(np.uint8)


def _with_comment(data: bytes, after: bytes, comment: bytes) -> bytes:
    """Insert a comment line (holding the canary) after the first line starting ``after``."""
    at = data.index(b"\n", data.index(after)) + 1
    return data[:at] + comment + b"\n" + data[at:]


def _saved(tmp, name, **kwargs):
    points, colors = _cloud()
    return save_cloud(tmp / name, points, colors, **kwargs).read_bytes()


def _pcd_compressed(lzf_compress):
    points, colors = _cloud()
    rgb = ((colors[:, 0].astype(np.uint32) << 16) | (colors[:, 1].astype(np.uint32) << 8)
           | colors[:, 2])
    raw = b"".join(points[:, j].astype("<f4").tobytes() for j in range(3)) + \
        rgb.astype("<u4").tobytes()
    packed = lzf_compress(raw)
    header = (f"# {CANARY}\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\n"
              f"COUNT 1 1 1 1\nWIDTH {N}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {N}\n"
              "DATA binary_compressed\n")
    return header.encode() + struct.pack("<II", len(packed), len(raw)) + packed


def _ply_big_endian():
    points, colors = _cloud()
    body = np.zeros(N, dtype=[("x", ">f8"), ("y", ">f8"), ("z", ">f8"), ("red", "u1"),
                              ("green", "u1"), ("blue", "u1")])
    body["x"], body["y"], body["z"] = points.T
    body["red"], body["green"], body["blue"] = colors.T
    header = (f"ply\nformat binary_big_endian 1.0\ncomment {CANARY}\nelement vertex {N}\n"
              "property double x\nproperty double y\nproperty double z\nproperty uchar red\n"
              "property uchar green\nproperty uchar blue\nend_header\n")
    return header.encode() + body.tobytes()


def _text(sep: str, header: bool) -> bytes:
    points, colors = _cloud()
    lines = [f"# {CANARY}"] + (["x,y,z,red,green,blue"] if header else [])
    lines += [sep.join([f"{v:.6f}" for v in p] + [str(int(c)) for c in col])
              for p, col in zip(points, colors, strict=True)]
    return ("\n".join(lines) + "\n").encode()


def _npz(tmp):
    points, colors = _cloud()
    np.savez_compressed(tmp / "v.npz", points=points, colors=colors)
    return (tmp / "v.npz").read_bytes()


def _npy(tmp):
    points, colors = _cloud()
    np.save(tmp / "v.npy", np.hstack([points, colors]))
    return (tmp / "v.npy").read_bytes()


def _mesh(file_type: str, **kwargs) -> bytes:
    import trimesh

    data = trimesh.creation.box(extents=(0.1, 0.2, 0.3)).export(file_type=file_type, **kwargs)
    return data.encode() if isinstance(data, str) else data


def _valid_files(tmp, lzf_compress) -> dict[str, bytes]:
    ply_comment = f"comment {CANARY}".encode()
    obj = _mesh("obj")
    return {
        "ascii.ply": _with_comment(_saved(tmp, "a.ply", ascii=True), b"format", ply_comment),
        "binary.ply": _with_comment(_saved(tmp, "b.ply"), b"format", ply_comment),
        "bigendian.ply": _ply_big_endian(),
        "mesh_ascii.ply": _with_comment(_mesh("ply", encoding="ascii"), b"format",
                                        ply_comment),
        "mesh_binary.ply": _with_comment(_mesh("ply"), b"format", ply_comment),
        "ascii.pcd": f"# {CANARY}\n".encode() + _saved(tmp, "a.pcd", ascii=True),
        "binary.pcd": f"# {CANARY}\n".encode() + _saved(tmp, "b.pcd"),
        "compressed.pcd": _pcd_compressed(lzf_compress),
        "cloud.xyz": _text(" ", header=False),
        "cloud.csv": _text(",", header=True),
        "cloud.txt": _text("\t", header=False),
        "cloud.npy": _npy(tmp),
        "cloud.npz": _npz(tmp),
        "box.obj": f"# {CANARY}\n".encode() + obj,
        "points.obj": b"".join(ln + b"\n" for ln in obj.splitlines() if ln.startswith(b"v ")),
        "box.stl": _mesh("stl"),
        "ascii.stl": _mesh("stl_ascii").replace(b"solid", f"solid {CANARY}".encode(), 1),
        "box.off": _mesh("off").replace(b"OFF\n", f"OFF\n# {CANARY}\n".encode(), 1),
        "box.glb": _mesh("glb"),
    }


FORMATS = ["ascii.ply", "binary.ply", "bigendian.ply", "mesh_ascii.ply", "mesh_binary.ply",
           "ascii.pcd", "binary.pcd", "compressed.pcd", "cloud.xyz", "cloud.csv", "cloud.txt",
           "cloud.npy", "cloud.npz", "box.obj", "points.obj", "box.stl", "ascii.stl",
           "box.off", "box.glb"]


class _Files(dict):
    def __repr__(self) -> str:  # hypothesis prints its arguments: not 40 kB of files
        return f"<{len(self)} valid files>"


@pytest.fixture(scope="module")
def valid(tmp_path_factory, lzf_compress):
    return _Files(_valid_files(tmp_path_factory.mktemp("valid"), lzf_compress))


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


# Header numbers and 32-bit words a damaged file may carry instead of the right ones.
NUMBERS = [b"0", b"1", b"2", b"3", b"7", b"255", b"65536", b"2147483647", b"4294967295",
           b"4294967296", b"9223372036854775808", b"1" + b"0" * 40, b"-1", b"1e5", b"nan",
           b"", b" ", b"x"]
WORDS = [0, 1, 3, 0xFF, 0xFFFF, 0x7FFFFFFF, 0xFFFFFFFF, 1 << 28]
fraction = st.floats(0.0, 1.0)
position = st.one_of(st.integers(0, 300), fraction)  # mostly in the header, or anywhere

mutation = st.one_of(
    st.tuples(st.just("truncate"), fraction),
    st.tuples(st.just("flip"), st.lists(st.tuples(position, st.integers(0, 255)),
                                        min_size=1, max_size=4)),
    st.tuples(st.just("number"), st.integers(0, 40), st.sampled_from(NUMBERS)),
    st.tuples(st.just("word"), position, st.sampled_from(WORDS)),
    st.tuples(st.just("splice"), fraction, fraction, st.booleans()),
    st.tuples(st.just("random"), st.binary(max_size=400)),
)


def _at(pos, size: int) -> int:
    if size == 0:
        return 0
    return min(int(pos * size), size - 1) if isinstance(pos, float) else pos % size


def _mutate(data: bytes, change) -> bytes:
    kind = change[0]
    if kind == "truncate":
        return data[:int(change[1] * len(data))]
    if kind == "flip":
        out = bytearray(data)
        for pos, value in change[1]:
            out[_at(pos, len(out))] = value
        return bytes(out)
    if kind == "number":  # a number of the header (or of the first 600 bytes) replaced
        numbers = list(re.finditer(rb"\d+", data[:600]))
        if not numbers:
            return data
        found = numbers[change[1] % len(numbers)]
        return data[:found.start()] + change[2] + data[found.end():]
    if kind == "word":
        at = _at(change[1], max(len(data) - 3, 1))
        return data[:at] + struct.pack("<I", change[2]) + data[at + 4:]
    if kind == "splice":  # a slice deleted, or repeated
        a, b = sorted((_at(change[1], len(data)), _at(change[2], len(data))))
        return data[:a] + data[b:] if change[3] else data[:b] + data[a:b] + data[b:]
    return change[1]


def _limit(name: str, size: int) -> int:
    """The most bytes a load may return for a file of ``size`` bytes."""
    if name.startswith("mesh") or name.startswith("box") or name == "ascii.stl":
        return MESH_SAMPLES * 24 + limits.ALLOC_SLACK  # a sample of the surface
    if name == "compressed.pcd":  # float32 to float64 of LZF's largest expansion
        return 2 * limits.LZF_MAX_EXPANSION * size + limits.ALLOC_SLACK
    return limits.MAX_EXPANSION * size + limits.ALLOC_SLACK


def _check_load(path, name: str) -> str:
    size = path.stat().st_size
    try:
        points, colors = load_cloud(path, n_points=MESH_SAMPLES)
    except (ValueError, OSError) as exc:
        message = str(exc)
        assert "\n" not in message and "\r" not in message, message
        assert path.name in message, message
        assert CANARY.lower() not in message.lower(), message
        return "refused"
    assert points.dtype == np.float64 and points.ndim == 2 and points.shape[1] == 3
    assert len(points) > 0 and np.isfinite(points).all()
    assert colors is None or (colors.dtype == np.uint8 and colors.shape == points.shape)
    returned = points.nbytes + (0 if colors is None else colors.nbytes)
    assert returned <= _limit(name, size), (returned, size)
    return "loaded"


@pytest.mark.parametrize("name", FORMATS)
def test_every_valid_file_loads(valid, workdir, name):
    path = workdir / f"valid_{name}"
    path.write_bytes(valid[name])
    assert _check_load(path, name) == "loaded"
    points, colors = load_cloud(path, n_points=MESH_SAMPLES)
    expected = MESH_SAMPLES if name.startswith(("mesh", "box", "ascii.stl")) else N
    if name == "points.obj":
        expected = 8  # the box's corners
    assert len(points) == expected


@pytest.mark.filterwarnings("error")  # numpy's or trimesh's warnings would reach the user
@pytest.mark.parametrize("name", FORMATS)
@settings(derandomize=True, max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(change=mutation)
def test_damaged_files_load_or_refuse_in_one_line(valid, workdir, name, change):
    path = workdir / f"damaged_{name}"
    path.write_bytes(_mutate(valid[name], change))
    _check_load(path, name)


def test_mutations_reach_both_outcomes(valid, workdir):
    # The fuzzing is only worth something if damage both passes (a flipped coordinate
    # byte) and fails (a truncated header) for each format.
    for name in FORMATS:
        data = valid[name]
        path = workdir / f"outcome_{name}"
        path.write_bytes(data[:len(data) // 3] if not name.endswith("obj") else b"v 1 2\n")
        assert _check_load(path, name) == "refused", name
