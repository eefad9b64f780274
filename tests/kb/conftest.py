"""Fixtures of the knowledge-base tests: execution results to feed, and processes that start
together."""

from __future__ import annotations

import contextlib
import io
import json
import multiprocessing

import pytest

# fork: the children share the parent's imports and start in milliseconds, so processes
# released by one barrier really race (spawn would import graspkb in each, seconds apart)
CONTEXT = multiprocessing.get_context("fork")


def _write_result(path, attempts=((True, "g1"), (False, "g2"))):
    """An execution result of `attempts` (success, grasp) on a cylinder's side; no context
    features, so each adds to the counted rank pool."""
    path.write_text(json.dumps({"graspkb": "execution-result", "version": 1,
                                "task": "pick_lift", "attempts": [
        {"rank": i + 1, "grasp": g, "primitive": "cylinder", "approach": "side",
         "part": "middle", "success": ok} for i, (ok, g) in enumerate(attempts)]}))
    return path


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


def run_together(argvs, timeout=60.0):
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


@pytest.fixture
def write_result():
    """``write_result(path, attempts=((True, "g1"), (False, "g2")))``: an execution result
    of (success, grasp) attempts on a cylinder's side, without context features."""
    return _write_result
