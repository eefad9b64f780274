"""Fault injection on the knowledge base: kill -9 and concurrent writers, with real CLI processes.

Not a test (it takes minutes and its timings vary): a seeded attack that checks the
promises of :mod:`kb.store` from the outside.

1. **kill -9** ``graspkb learn`` (into an existing KB and into a new path) and ``graspkb
   feedback`` at seeded random delays over the command's measured run time, then read the KB
   read-only (a hot journal left by the kill must read as the state before it). Each KB
   must be the previous state or the complete new state; a new path must hold nothing or
   the complete KB.
2. **concurrent writers**: several ``graspkb feedback`` processes on one result file, and
   ``graspkb learn`` processes on one log, started together (counted once); processes on
   different files (every one counted).

A KB's *state* is compared by its counts: the sum of every count table, the rank pool's
successes and failures, the stored trials and the multiset of provenance ``(kind,
sha256)``. It prints one line per scenario and a summary table: kills (processes killed
while running), intact (previous or new state), half-written (neither: a count lost or
added twice inside one learn), double counts (a file counted more than once), lost counts
(a file fed but not counted).

Run: ``.venv/bin/python benchmarks/faults.py`` (``--kills 50 --rounds 6 --seed 0``).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

# Run as a script, this folder comes first on sys.path and learning.py here would shadow the
# `learning` package: drop that entry (as benchmarks/learning.py does).
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

import numpy as np  # noqa: E402

GRASPKB = [sys.executable, "-m", "graspkb.synthesis.cli"]
COUNT_TABLES = ("pair_counts", "region_counts", "task_primitive_counts",
                "grasp_primitive_counts", "grasp_task_counts", "component_counts",
                "grasp_feature_counts")


def _bench_learning():
    """benchmarks/learning.py (its model writer and log generator), loaded by path."""
    spec = importlib.util.spec_from_file_location(
        "bench_learning", Path(__file__).with_name("learning.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def state(path: Path) -> tuple | None:
    """The counts of the KB at ``path`` (None: no file), read through a read-only
    :class:`kb.KnowledgeBase` open, as a read-only command would."""
    from graspkb.kb import KnowledgeBase

    if not path.exists():
        return None
    with KnowledgeBase.open(path, readonly=True) as kb:
        con = kb._con
        sums = tuple(round(float(con.execute(
            f"SELECT COALESCE(SUM({'n' if t == 'grasp_feature_counts' else 'count'}), 0) "
            f"FROM {t}").fetchone()[0]), 6) for t in COUNT_TABLES)
        pool = con.execute("SELECT COALESCE(SUM(successes), 0), COALESCE(SUM(failures), 0) "
                           "FROM rank_pool").fetchone()
        trials = con.execute("SELECT COUNT(*) FROM rank_pool_trials").fetchone()[0]
        prov = tuple(sorted(con.execute("SELECT kind, sha256 FROM provenance").fetchall()))
    return sums, tuple(pool), trials, prov


def _counted(st: tuple | None, sha: str) -> int:
    return 0 if st is None else sum(1 for _, s in st[3] if s == sha)


def _result(path: Path, i: int) -> Path:
    """Execution result ``i``: i + 1 successes of g1 and one failure of g2 on a cylinder."""
    attempts = [{"rank": k + 1, "grasp": "g1", "primitive": "cylinder", "approach": "side",
                 "success": True} for k in range(i + 1)]
    attempts.append({"rank": i + 2, "grasp": "g2", "primitive": "cylinder",
                     "approach": "side", "success": False})
    path.write_text(json.dumps({"graspkb": "execution-result", "version": 1,
                                "task": "pick_lift", "attempts": attempts}))
    return path


@dataclass
class Tally:
    """One scenario's outcome counts."""

    name: str
    runs: int = 0
    kills: int = 0  # killed while running (not finished before the signal)
    intact: int = 0  # previous or complete new state
    half: int = 0  # neither
    double: int = 0  # a file counted more than once
    lost: int = 0  # a file that should count and does not
    hot: int = 0  # a hot journal was left beside the KB
    unreadable: int = 0  # the read-only open failed
    notes: Counter = field(default_factory=Counter)


def _copy_kb(src: Path, dst: Path) -> None:
    for p in (dst, dst.with_name(dst.name + "-journal")):
        p.unlink(missing_ok=True)
    shutil.copyfile(src, dst)


def _run(argv: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(GRASPKB + argv, capture_output=True, text=True, check=False)


def _timed(argv: list[str], prepare) -> float:
    prepare()
    t0 = time.perf_counter()
    done = _run(argv)
    if done.returncode != 0:
        raise SystemExit(f"reference run failed: {' '.join(argv)}\n{done.stderr}")
    return time.perf_counter() - t0


def kill_scenario(name: str, argv: list[str], kb: Path, prepare, before, after, sha: str,
                  n: int, duration: float, rng: np.random.Generator) -> Tally:
    """``n`` runs of ``argv`` killed (SIGKILL) after a seeded delay: half uniform in
    [0.2, 1.1] × the run time ``duration``, half in [0.85, 1.05] × it, where the write
    transaction is (the end of the run); ``kb`` must then read as ``before`` or
    ``after``. ``duration`` follows the runs that finish before their kill (the load of a
    shared machine changes)."""
    tally = Tally(name)
    journal = kb.with_name(kb.name + "-journal")
    for i in range(n):
        prepare()
        proc = subprocess.Popen(GRASPKB + argv, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        lo, hi = (0.2, 1.1) if i % 2 == 0 else (0.85, 1.05)
        factor = float(rng.uniform(lo, hi))
        t0 = time.perf_counter()
        while proc.poll() is None and time.perf_counter() - t0 < factor * duration:
            time.sleep(0.005)
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            tally.kills += 1
            if factor >= 1.0:  # still running past the estimate: the machine is slower
                duration *= 1.05
        else:  # finished first: follow the run time the machine gives now (its load)
            duration = 0.8 * duration + 0.2 * (time.perf_counter() - t0)
        proc.wait()
        tally.runs += 1
        tally.hot += journal.exists() and journal.stat().st_size > 0
        try:
            st = state(kb)
        except Exception as exc:  # noqa: BLE001 - counted and shown, the attack goes on
            tally.unreadable += 1
            tally.notes[str(exc)[:90]] += 1
            continue
        if st == before or st == after:
            tally.intact += 1
            tally.notes["previous state" + (" (no KB)" if before is None else "")
                        if st == before else "complete new state"] += 1
        else:
            tally.half += 1
        tally.double += _counted(st, sha) > 1
        # a learn killed before its link leaves its staging file (never read as a KB)
        tally.notes["staging files left"] += sum(1 for p in kb.parent.iterdir()
                                                 if ".learning-" in p.name)
    return tally


def concurrent_scenario(name: str, argvs_per_round, kb: Path, prepare, expected: list,
                        shas_per_round, rounds: int) -> Tally:
    """``rounds`` rounds of the command lines of one round started at once; the KB must
    then equal one of the ``expected`` states (those of the commands run one after the
    other, in any order) with each sha counted exactly once."""
    tally = Tally(name)
    for r in range(rounds):
        prepare()
        argvs = argvs_per_round(r)
        procs = [subprocess.Popen(GRASPKB + a, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True) for a in argvs]
        codes = [p.wait() for p in procs]
        for p in procs:
            err = p.stderr.read().strip()
            if err:  # e.g. "graspkb: error: result0.json was already fed to …"
                tally.notes["refused: " + err.splitlines()[-1].replace(
                    str(kb.parent.parent) + os.sep, "").split(" (")[0][16:80]] += 1
            p.stderr.close()
        tally.runs += len(procs)
        st = state(kb)
        for sha in shas_per_round(r):
            k = _counted(st, sha)
            tally.double += k > 1
            tally.lost += k == 0
        if st in expected:
            tally.intact += 1
        else:
            tally.half += 1
        tally.notes[f"exit codes {sorted(Counter(codes).items())}"] += 1
    return tally


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--kills", type=int, default=50, help="kills per command (50)")
    parser.add_argument("--rounds", type=int, default=6, help="concurrent rounds (6)")
    parser.add_argument("--writers", type=int, default=6, help="processes per round (6)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    sys.stdout.reconfigure(line_buffering=True)  # progress shows when piped to a file

    from graspkb.kb.files import file_sha256
    from graspkb.learning import learn

    bench = _bench_learning()
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="graspkb-faults-") as tmp:
        tmp = Path(tmp)
        models = tmp / "models"
        objects = bench.write_models(models)[:1]  # one model: each learn decomposes it
        logs = []
        for i in range(3):  # small half-labelled logs (40 trials of 100 frames), seeds 0-2
            logs.append(tmp / f"log{i}.parquet")
            bench.generate(40, 100, objects, seed=args.seed + i).to_parquet(logs[-1])
        results = [_result(tmp / f"result{i}.json", i) for i in range(args.writers)]
        base = tmp / "base.sqlite"
        learn([logs[0]], models, base)
        work = tmp / "work" / "kb.sqlite"
        work.parent.mkdir()
        before = state(base)

        def reset():
            _copy_kb(base, work)

        def no_kb():
            shutil.rmtree(work.parent)
            work.parent.mkdir()

        learn_argv = ["learn", str(logs[1]), "--models", str(models), "--kb", str(work)]
        t_learn = _timed(learn_argv, reset)
        after_learn = state(work)
        t_new = _timed(learn_argv, no_kb)
        after_new = state(work)
        fb_argv = ["feedback", str(results[0]), "--kb", str(work)]
        t_fb = _timed(fb_argv, reset)
        after_fb = state(work)
        print(f"reference runs: learn {t_learn:.2f} s (new KB {t_new:.2f} s), feedback "
              f"{t_fb:.2f} s; kills at 0.2-1.1 x that (every other one at 0.85-1.05 x, the "
              f"write), seed {args.seed}")

        sha_log1, sha_r0 = file_sha256(logs[1]), file_sha256(results[0])
        n_new = max(args.kills // 2, 1)
        tallies = [
            kill_scenario("kill -9 learn (existing KB)", learn_argv, work, reset, before,
                          after_learn, sha_log1, args.kills, t_learn, rng),
            kill_scenario("kill -9 learn (new KB path)", learn_argv, work, no_kb, None,
                          after_new, sha_log1, n_new, t_new, rng),
            kill_scenario("kill -9 feedback", fb_argv, work, reset, before, after_fb,
                          sha_r0, args.kills, t_fb, rng),
        ]

        # concurrent writers; the expected states come from sequential runs (unlabelled
        # trials are typed by the classifier learned so far: two logs give two orders)
        def sequential(prepare, argvs):
            prepare()
            for a in argvs:
                done = _run(a)
                if done.returncode != 0:
                    raise SystemExit(f"reference run failed: {' '.join(a)}\n{done.stderr}")
            return state(work)

        fb_each = [["feedback", str(p), "--kb", str(work)] for p in results]
        learn_each = [["learn", str(p), "--models", str(models), "--kb", str(work)]
                      for p in logs[1:]]
        after_all_fb = sequential(reset, fb_each)
        two_logs = [sequential(reset, learn_each), sequential(reset, learn_each[::-1])]
        two_new = [sequential(no_kb, learn_each), sequential(no_kb, learn_each[::-1])]
        shas = {str(p): file_sha256(p) for p in [*results, *logs]}
        half_rounds = max(args.rounds // 2, 1)
        tallies += [
            concurrent_scenario(
                f"{args.writers} x feedback, same file", lambda r: [fb_argv] * args.writers,
                work, reset, [after_fb], lambda r: [sha_r0], args.rounds),
            concurrent_scenario(
                f"{args.writers} x feedback, different files", lambda r: fb_each, work,
                reset, [after_all_fb], lambda r: [shas[str(p)] for p in results],
                args.rounds),
            concurrent_scenario(
                "2 x learn, same log", lambda r: [learn_argv] * 2, work, reset,
                [after_learn], lambda r: [sha_log1], half_rounds),
            concurrent_scenario(
                "2 x learn, same log, new KB", lambda r: [learn_argv] * 2, work, no_kb,
                [after_new], lambda r: [sha_log1], half_rounds),
            concurrent_scenario(
                "2 x learn, different logs", lambda r: learn_each, work, reset, two_logs,
                lambda r: [shas[str(p)] for p in logs[1:]], half_rounds),
            concurrent_scenario(
                "2 x learn, different logs, new KB", lambda r: learn_each, work, no_kb,
                two_new, lambda r: [shas[str(p)] for p in logs[1:]], half_rounds),
        ]

        for t in tallies:
            notes = "; ".join(f"{k}: {v}" for k, v in sorted(t.notes.items()) if v)
            print(f"{t.name}: {notes}")
        head = (f"{'scenario':38s} {'runs':>5s} {'kills':>5s} {'hot':>4s} {'intact':>6s} "
                f"{'half':>5s} {'unread':>6s} {'double':>6s} {'lost':>5s}")
        print()
        print(head)
        print("-" * len(head))
        for t in tallies:
            print(f"{t.name:38s} {t.runs:5d} {t.kills:5d} {t.hot:4d} {t.intact:6d} "
                  f"{t.half:5d} {t.unreadable:6d} {t.double:6d} {t.lost:5d}")
        total = Tally("total")
        for t in tallies:
            for k in ("runs", "kills", "hot", "half", "unreadable", "double", "lost"):
                setattr(total, k, getattr(total, k) + getattr(t, k))
        print("-" * len(head))
        print(f"{'total':38s} {total.runs:5d} {total.kills:5d} {total.hot:4d} {'':6s} "
              f"{total.half:5d} {total.unreadable:6d} {total.double:6d} {total.lost:5d}")
        print(f"\n{time.perf_counter() - t_start:.0f} s")
    bad = total.half + total.unreadable + total.double + total.lost
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
