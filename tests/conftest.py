"""Shared pytest fixtures."""

from __future__ import annotations

import contextlib
import io
import multiprocessing

import numpy as np
import pytest

# Processes started by fork share the parent's imports, so they reach the barrier together:
# a real race between writers.
CONTEXT = multiprocessing.get_context("fork")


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


def _cli_child(barrier, queue, argv):
    from graspkb.synthesis.cli import main

    err = io.StringIO()
    status = None  # a crash (a traceback) is reported, not waited for
    try:
        barrier.wait()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            status = main(argv)
    except BaseException:
        import traceback

        err.write(traceback.format_exc())
    finally:
        queue.put((status, err.getvalue()))


def run_together(argvs, timeout=120.0):
    """Run ``graspkb`` command lines in separate processes released by one barrier; return
    ``[(exit status, stderr)]`` in completion order."""
    barrier = CONTEXT.Barrier(len(argvs))
    queue = CONTEXT.Queue()
    procs = [CONTEXT.Process(target=_cli_child, args=(barrier, queue, list(a)))
             for a in argvs]
    for p in procs:
        p.start()
    out = [queue.get(timeout=timeout) for _ in procs]
    for p in procs:
        p.join(timeout)
        assert p.exitcode == 0, f"child died with exit code {p.exitcode}"
    return out


@pytest.fixture
def together():
    """``together(argvs)``: run command lines in processes started at once."""
    return run_together
