"""Fixtures of the decomposition tests: constructed scenes whose right answer is known, and an
LZF compressor for binary_compressed PCD files.

Each fixture is a function (a test calls it with its own ``rng`` and sizes).
"""

from __future__ import annotations

import numpy as np
import pytest


def _box_surface(rng, n, lo, hi):
    """n points uniformly on the faces of the axis-aligned box [lo, hi] (not area-weighted,
    which does not matter here)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pts = rng.uniform(lo, hi, size=(n, 3))
    axis = rng.integers(0, 3, n)
    side = rng.integers(0, 2, n).astype(bool)
    pts[np.arange(n), axis] = np.where(side, hi[axis], lo[axis])
    return pts


def _table_scene(rng, n_table=6000, n_box=2000, noise=0.001):
    """A 0.6 m x 0.6 m table z = 0 with 1 mm noise and a 10 x 6 x 8 cm box standing on it
    (its bottom face hidden on the table, so drawn 5 mm up and dropped)."""
    table = np.column_stack([rng.uniform(-0.3, 0.3, (n_table, 2)),
                             rng.normal(0.0, noise, n_table)])
    box = _box_surface(rng, n_box, [-0.05, -0.03, 0.0], [0.05, 0.03, 0.08])
    box = box[box[:, 2] > 0.0]  # no hidden bottom face
    return table, box


def _angle_deg(u, v):
    return np.degrees(np.arccos(np.clip(abs(u @ v) / np.linalg.norm(u) / np.linalg.norm(v),
                                        -1, 1)))


@pytest.fixture
def box_surface():
    """``box_surface(rng, n, lo, hi)``: n points on the faces of an axis-aligned box."""
    return _box_surface


@pytest.fixture
def table_scene():
    """``table_scene(rng, n_table=6000, n_box=2000, noise=0.001)``: (table, box) points of a
    0.6 m table at z = 0 and a 10 x 6 x 8 cm box on it."""
    return _table_scene


@pytest.fixture
def angle_deg():
    """``angle_deg(u, v)``: the angle between two lines (either sign), degrees."""
    return _angle_deg


@pytest.fixture(scope="session")
def lzf_compress():
    """A greedy LZF compressor (liblzf format), written from the format's description, to
    make binary_compressed PCD files with back-references."""

    def _compress(data: bytes) -> bytes:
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

    return _compress


@pytest.fixture
def cloud(rng):
    """500 points in a 40 cm cube with random colours (the I/O tests' cloud)."""
    points = rng.uniform(-0.2, 0.2, size=(500, 3))
    colors = rng.integers(0, 256, size=(500, 3)).astype(np.uint8)
    return points, colors
