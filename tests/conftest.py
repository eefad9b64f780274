"""Shared pytest fixtures."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture
def damage_kb():
    """``damage_kb(path, table)`` overwrites the root page of ``table`` in the SQLite file
    ``path`` with seeded garbage (a disk or copy gone bad)."""
    import sqlite3

    def damage(path, table):
        con = sqlite3.connect(path)
        root = con.execute("SELECT rootpage FROM sqlite_master WHERE name = ?",
                           (table,)).fetchone()[0]
        page = con.execute("PRAGMA page_size").fetchone()[0]
        con.close()
        with open(path, "r+b") as fh:
            fh.seek((root - 1) * page)
            fh.write(np.random.default_rng(0).integers(0, 256, page, dtype=np.uint8).tobytes())

    return damage
