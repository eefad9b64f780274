"""Stable-grasp detection from the tactile forces (core Section 4.4).

A frame is *in grasp* when at least ``min_fingers`` fingertips, the thumb among them, press
harder than ``force_threshold``; a stable grasp is a run of consecutive in-grasp frames of
one trial lasting at least ``min_duration`` (first to last frame). The first such run of a
trial is its stable grasp — the initial grasp the core paper studies; trials without one
are reported. Vectorised over all frames (run-length encoding, no per-frame loop).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb import constants

__all__ = ["StableGrasps", "StableGraspDetector", "stable_grasp_runs"]


@dataclass(frozen=True)
class StableGrasps:
    """Result of :meth:`StableGraspDetector.detect`.

    Attributes
    ----------
    mask : ndarray of bool, shape (n_frames,)
        Frames of each trial's stable grasp.
    contact : ndarray of bool, shape (n_frames, 5)
        Fingertips above the force threshold (thumb, index, middle, ring, little).
    trials : ndarray, shape (n_trials,)
        Trial codes that have a stable grasp.
    without : ndarray, shape (m,)
        Trial codes that have none.
    start, stop : ndarray of float, shape (n_trials,)
        Time of the first and last frame of each stable grasp (s).
    """

    mask: NDArray[np.bool_]
    contact: NDArray[np.bool_]
    trials: NDArray[np.int64]
    without: NDArray[np.int64]
    start: NDArray[np.float64]
    stop: NDArray[np.float64]


def stable_grasp_runs(
    trial: ArrayLike,
    t: ArrayLike,
    forces: ArrayLike,
    force_threshold: float = constants.STABLE_FORCE_THRESHOLD,
    min_fingers: int = constants.STABLE_MIN_FINGERS,
    min_duration: float = constants.STABLE_MIN_DURATION,
) -> StableGrasps:
    """Find each trial's first stable grasp.

    Parameters
    ----------
    trial : array_like of int, shape (n,)
        Trial code per frame; frames of a trial contiguous, in time order.
    t : array_like, shape (n,)
        Time (s).
    forces : array_like, shape (n, 5)
        Fingertip forces (N), thumb first (``kb.vocabulary.FINGERS`` order).
    force_threshold, min_fingers, min_duration
        See the module docstring.
    """
    trial = np.asarray(trial, dtype=np.int64)
    t = np.asarray(t, dtype=np.float64)
    forces = np.asarray(forces, dtype=np.float64)
    n = trial.shape[0]
    if forces.shape != (n, 5) or t.shape != (n,):
        raise ValueError(f"need trial (n,), t (n,) and forces (n, 5), got {trial.shape}, "
                         f"{t.shape} and {forces.shape}")
    if min_fingers < 2:
        raise ValueError(f"a grasp needs at least two fingers, got min_fingers={min_fingers}")
    contact = forces > force_threshold
    in_grasp = contact[:, 0] & (contact.sum(axis=1) >= min_fingers)
    all_trials = np.unique(trial)
    if n == 0:
        empty = np.zeros(0, dtype=np.int64)
        return StableGrasps(np.zeros(0, bool), contact, empty, all_trials, np.zeros(0),
                            np.zeros(0))
    # Run-length encoding: a run starts where the trial or the in-grasp state changes.
    starts = np.ones(n, dtype=bool)
    starts[1:] = (trial[1:] != trial[:-1]) | (in_grasp[1:] != in_grasp[:-1])
    first = np.flatnonzero(starts)
    last = np.append(first[1:], n) - 1
    duration = t[last] - t[first]
    good = in_grasp[first] & (duration >= min_duration - 1e-12)
    good_runs = np.flatnonzero(good)
    # First qualifying run per trial (runs are in trial, then time, order).
    run_trials, keep = np.unique(trial[first[good_runs]], return_index=True)
    chosen = good_runs[keep]
    mask = np.zeros(n, dtype=bool)
    run_id = np.cumsum(starts) - 1
    is_chosen = np.zeros(first.size, dtype=bool)
    is_chosen[chosen] = True
    mask[:] = is_chosen[run_id]
    without = np.setdiff1d(all_trials, run_trials)
    return StableGrasps(mask, contact, run_trials, without, t[first[chosen]], t[last[chosen]])


class StableGraspDetector:
    """Per trial, the frames of its stable grasp (see :func:`stable_grasp_runs`).

    Parameters
    ----------
    force_threshold : float
        N; a fingertip above it is in contact.
    min_fingers : int
        Fingers in contact, the thumb among them.
    min_duration : float
        s, from the first to the last frame of the run.
    """

    def __init__(self, force_threshold: float = constants.STABLE_FORCE_THRESHOLD,
                 min_fingers: int = constants.STABLE_MIN_FINGERS,
                 min_duration: float = constants.STABLE_MIN_DURATION) -> None:
        self.force_threshold = force_threshold
        self.min_fingers = min_fingers
        self.min_duration = min_duration

    def detect(self, trial: ArrayLike, t: ArrayLike, forces: ArrayLike) -> StableGrasps:
        """Run the detection; arrays as :func:`stable_grasp_runs`."""
        return stable_grasp_runs(trial, t, forces, self.force_threshold, self.min_fingers,
                                 self.min_duration)
