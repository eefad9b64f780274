"""Replaying executed grasps and human demonstrations on the simulated hand (issue 7).

* :func:`replay_result` re-runs the attempts of an execution result (``graspkb execute
  --json``) from its grasp list, recording them.
* :func:`replay_log` plays a demonstration trial kinematically: the hand base follows the
  logged wrist pose, the joints follow the fingertips — retargeted by inverse kinematics
  (:func:`retarget`, damped least squares over the joint vector with the forward kinematics
  of :class:`~synthesis.hand.HandModel`) — and the object follows its logged pose.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kb.vocabulary import FINGERS
from synthesis.hand import HandModel

__all__ = ["replay_log", "replay_result", "retarget"]

log = logging.getLogger(__name__)

_SMOOTHING = 1e-3  # m per rad: a light pull towards the previous posture (redundancy)


def retarget(
    hand: HandModel,
    targets: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    smoothing: float = _SMOOTHING,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint vector whose fingertips reach the targets (least squares within the limits).

    Parameters
    ----------
    hand : HandModel
    targets : array_like, shape (5, 3)
        Fingertip positions (thumb … little) in the hand frame, m; NaN rows are ignored.
    q0 : array_like, shape (n,), optional
        Start (and the posture the smoothing term pulls towards); default the flat hand.
    smoothing : float
        Weight (m/rad) of ``q - q0`` in the residual.

    Returns
    -------
    q : ndarray, shape (n,)
        Joint angles, rad.
    errors : ndarray, shape (5,)
        Distance of each fingertip to its target, m (NaN for an ignored finger).
    """
    from scipy.optimize import least_squares

    T = np.asarray(targets, dtype=np.float64)
    if T.shape != (len(FINGERS), 3):
        raise ValueError(f"targets must have shape (5, 3) (thumb ... little), got {T.shape}")
    valid = np.all(np.isfinite(T), axis=1)
    n = len(hand.joint_names)
    start = hand.neutral_posture() if q0 is None else hand.clip(np.asarray(q0, dtype=float))
    start = np.clip(start, hand.lower + 1e-6, hand.upper - 1e-6)
    eps = 1e-6

    def residual(q: NDArray) -> NDArray:
        tips = hand.fingertip_positions(q)[valid]
        return np.concatenate([(tips - T[valid]).ravel(), smoothing * (q - start)])

    def jacobian(q: NDArray) -> NDArray:
        batch = q + eps * np.eye(n)  # forward differences, one batched FK call
        tips = hand.fingertip_positions(np.vstack([q, batch]))[:, valid]
        d = (tips[1:] - tips[0]).reshape(n, -1).T / eps
        return np.vstack([d, smoothing * np.eye(n)])

    sol = least_squares(residual, start, jac=jacobian, bounds=(hand.lower, hand.upper),
                        method="trf", xtol=1e-8, ftol=1e-10, max_nfev=60)
    tips = hand.fingertip_positions(sol.x)
    errors = np.where(valid, np.linalg.norm(tips - np.nan_to_num(T), axis=1), np.nan)
    return sol.x, errors


def _pose(x: float, y: float, z: float, roll: float, pitch: float, yaw: float) -> NDArray:
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()  # DESIGN.md
    T[:3, 3] = (x, y, z)
    return T


def _read_frames(path: Path, trial: str) -> Any:
    try:
        from learning import read_log

        frames = read_log(path).frames
    except ImportError:  # pragma: no cover - learning is part of graspkb
        import pandas as pd

        frames = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    rows = frames[frames["trial"].astype(str) == str(trial)].sort_values("t")
    if rows.empty:
        some = ", ".join(map(str, frames["trial"].astype(str).unique()[:8]))
        raise ValueError(f"trial {trial!r} is not in {path.name} (trials: {some}, ...)")
    return rows


def _model_file(log_path: Path, name: str) -> Path | None:
    for folder in (log_path.parent / "models", log_path.parent.parent / "models"):
        for suffix in (".obj", ".ply", ".stl", ".off", ".glb", ".pcd", ".npy"):
            candidate = folder / f"{name}{suffix}"
            if candidate.exists():
                return candidate
    log.warning("no model of %r beside %s: replaying the hand only", name, log_path)
    return None


def _object_body(p: Any, client: int, model_path: Path | None) -> int | None:
    """A static, collision-free body showing the object (mesh hull or cloud hull)."""
    if model_path is None:
        return None
    import trimesh

    loaded = trimesh.load(model_path)
    if isinstance(loaded, trimesh.Scene):
        loaded = loaded.dump(concatenate=True)
    if isinstance(loaded, trimesh.Trimesh) and len(loaded.faces):
        vertices, faces = np.asarray(loaded.vertices), np.asarray(loaded.faces)
    else:
        from scipy.spatial import ConvexHull

        from decomposition import load_cloud

        vertices, _ = load_cloud(model_path)
        faces = ConvexHull(vertices).simplices
    visual = p.createVisualShape(p.GEOM_MESH, vertices=vertices.tolist(),
                                 indices=faces.ravel().tolist(),
                                 rgbaColor=[0.8, 0.3, 0.2, 1.0], physicsClientId=client)
    return p.createMultiBody(0.0, -1, visual, physicsClientId=client)


def replay_log(
    log_path: str | Path,
    trial: str,
    *,
    hand: str = "right",
    record: str | Path | None = None,
    gui: bool = False,
    every: int = 4,
) -> dict[str, Any]:
    """Play a demonstration trial on the simulated hand.

    Parameters
    ----------
    log_path : path
        Demonstration log (CSV or Parquet, DESIGN.md format); the object model is looked
        up in ``models/`` beside it.
    trial : str
        Trial id.
    hand : {"right", "left"}
    record : path, optional
        GIF (or PNG frames) of the replay, rendered with pybullet's TinyRenderer.
    gui : bool
        Show the pybullet window (headless with a warning when there is no display).
    every : int
        Retarget and render every ``every``-th tracker frame.

    Returns
    -------
    dict
        ``frames`` replayed, fingertip ``mean_error`` and ``max_error`` (m), ``q`` the
        retargeted joint trajectory (frames, n).
    """
    from synthesis.execution import _connect, _pos_quat, _Recorder
    from synthesis.urdf import write_hand_urdf

    path = Path(log_path)
    if not path.exists():
        raise FileNotFoundError(f"log not found: {path}")
    rows = _read_frames(path, trial)
    model = HandModel(hand)
    p, client = _connect(gui)
    recorder = _Recorder(record, every=1)
    errors, qs = [], []
    try:
        uid = p.loadURDF(str(write_hand_urdf(hand)), useFixedBase=True, physicsClientId=client)
        names = {p.getJointInfo(uid, i, physicsClientId=client)[1].decode(): i
                 for i in range(p.getNumJoints(uid, physicsClientId=client))}
        joint_ids = [names[n] for n in model.joint_names]
        body = _object_body(p, client, _model_file(path, str(rows["object"].iloc[0])))
        q = model.neutral_posture()
        for k, (_, r) in enumerate(rows.iloc[::max(int(every), 1)].iterrows()):
            tracker_T_wrist = _pose(*(float(r[f"wrist_{a}"]) for a in
                                      ("x", "y", "z", "roll", "pitch", "yaw")))
            tips = np.array([[r[f"{f}_x"], r[f"{f}_y"], r[f"{f}_z"], 1.0] for f in FINGERS],
                            dtype=np.float64)
            hand_tips = (np.linalg.inv(tracker_T_wrist) @ tips.T).T[:, :3]
            q, err = retarget(model, hand_tips, q)
            qs.append(q)
            errors.append(err)
            pos, quat = _pos_quat(tracker_T_wrist)
            p.resetBasePositionAndOrientation(uid, pos, quat, physicsClientId=client)
            for jid, value in zip(joint_ids, q, strict=True):
                p.resetJointState(uid, jid, float(value), physicsClientId=client)
            if body is not None:
                obj_pose = _pose(*(float(r[f"object_{a}"]) for a in
                                   ("x", "y", "z", "roll", "pitch", "yaw")))
                opos, oquat = _pos_quat(obj_pose)
                p.resetBasePositionAndOrientation(body, opos, oquat, physicsClientId=client)
                recorder.target = obj_pose[:3, 3]
            else:
                recorder.target = tracker_T_wrist[:3, 3]
            recorder.capture(p, client, k)
    finally:
        p.disconnect(client)
    recorder.write()
    e = np.asarray(errors)
    return {"trial": str(trial), "frames": len(qs), "mean_error": float(np.nanmean(e)),
            "max_error": float(np.nanmax(e)), "q": np.asarray(qs)}


def replay_result(
    result_path: str | Path,
    *,
    obj: Any = None,
    record: str | Path | None = None,
    gui: bool = False,
) -> list[Any]:
    """Re-execute (and record) the attempts of an execution result.

    The result names its object and grasp list (``graspkb execute --json``); the same
    grasps, in the same order, are executed again (every attempt, successes included), by
    the hand that executed them (the result's, else the grasp list's).
    """
    from synthesis.execution import execute, model_from_grasp_list
    from synthesis.grasp_list import read_grasp_list
    from synthesis.ranking import read_execution_result

    path = Path(result_path)
    doc = read_execution_result(path)
    if not doc.get("grasps"):
        raise ValueError(f"{path} does not name its grasp list; re-run `graspkb execute "
                         "--grasps GRASPS.json --json RESULT.json`")
    grasps_path = Path(doc["grasps"])
    if not grasps_path.is_absolute() and not grasps_path.exists():
        grasps_path = path.parent / grasps_path
    data = read_grasp_list(grasps_path)
    ranks = [a["rank"] for a in doc.get("attempts", [])]
    by_rank = {g.rank: g for g in data["grasps"]}
    grasps = [by_rank[r] for r in ranks if r in by_rank]
    if not grasps:
        raise ValueError(f"{path}: none of its attempts' ranks {ranks} is in {grasps_path}")
    target = obj if obj is not None else doc.get("object")
    stored = model_from_grasp_list(data)
    source = Path(str(target))
    from synthesis.commands.sim import _is_physical

    if source.exists() and not _is_physical(source) and stored is not None:
        target, model = stored, None
    else:
        model = stored
    return execute(grasps, target, world_T_object=data["world_T_object"], model=model,
                   hand=doc.get("hand") or data.get("hand") or "right", record=record, gui=gui,
                   stop_on_success=False)
