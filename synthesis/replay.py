"""Replaying executed grasps and human demonstrations on the simulated hand (issue 7).

* :func:`replay_result` re-runs the attempts of an execution result (``graspkb execute
  --json``) from the poses it recorded (an older result: from its grasp list, if that
  still holds them), recording them.
* :func:`replay_log` plays a demonstration trial kinematically: the hand base follows the
  logged wrist pose, the joints follow the fingertips — retargeted by inverse kinematics
  (:func:`retarget`, damped least squares over the joint vector with the forward kinematics
  of :class:`~synthesis.hand.HandModel`) — and the object follows its logged pose.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.vocabulary import FINGERS
from graspkb.synthesis.formats.documents import document_errors, document_path
from graspkb.synthesis.formats.result import check_replayable, read_result
from graspkb.synthesis.hand import HandModel

__all__ = ["ReplayPlan", "replay_log", "replay_plan", "replay_result", "retarget"]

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

    Raises
    ------
    ValueError
        ``targets`` is not of shape (5, 3).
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
        from graspkb.learning import read_log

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

    from graspkb.decomposition.io import MESH_EXTENSIONS

    loaded = None
    if model_path.suffix.lower() in MESH_EXTENSIONS:  # trimesh reads no .pcd or .npy
        loaded = trimesh.load(model_path)
        if isinstance(loaded, trimesh.Scene):
            loaded = loaded.dump(concatenate=True)
    if isinstance(loaded, trimesh.Trimesh) and len(loaded.faces):
        vertices, faces = np.asarray(loaded.vertices), np.asarray(loaded.faces)
    else:
        from scipy.spatial import ConvexHull

        from graspkb.decomposition import load_cloud

        vertices, _ = load_cloud(model_path)
        faces = ConvexHull(vertices).simplices
    visual = p.createVisualShape(p.GEOM_MESH, vertices=vertices.tolist(),
                                 indices=faces.ravel().tolist(),
                                 rgbaColor=[0.8, 0.3, 0.2, 1.0], physicsClientId=client)
    return p.createMultiBody(0.0, -1, visual, physicsClientId=client)


_POSE_COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")  # of a log's wrist_* and object_*


@dataclass
class _LogScene:
    """The pybullet scene of a log replay: the hand's body and joints, the object's body
    (None without a model) and the recorder."""

    p: Any
    client: int
    uid: int
    joint_ids: list[int]
    body: int | None
    recorder: Any

    @classmethod
    def load(cls, p: Any, client: int, model: HandModel, model_path: Path | None,
             recorder: Any) -> _LogScene:
        """The hand ``model``'s URDF and the object's model file loaded into ``client``."""
        from graspkb.synthesis.urdf import write_hand_urdf

        uid = p.loadURDF(str(write_hand_urdf(model.side)), useFixedBase=True,
                         physicsClientId=client)
        names = {p.getJointInfo(uid, i, physicsClientId=client)[1].decode(): i
                 for i in range(p.getNumJoints(uid, physicsClientId=client))}
        return cls(p, client, uid, [names[n] for n in model.joint_names],
                   _object_body(p, client, model_path), recorder)

    def show(self, k: int, q: NDArray, tracker_T_wrist: NDArray, row: Any) -> None:
        """Frame ``k``: the hand at ``tracker_T_wrist`` (4, 4) with joints ``q`` (rad),
        the object at the row's logged pose, captured."""
        from graspkb.synthesis.sim.scene import bullet_pose

        p, client = self.p, self.client
        pos, quat = bullet_pose(tracker_T_wrist)
        p.resetBasePositionAndOrientation(self.uid, pos, quat, physicsClientId=client)
        for jid, value in zip(self.joint_ids, q, strict=True):
            p.resetJointState(self.uid, jid, float(value), physicsClientId=client)
        if self.body is not None:
            obj_pose = _pose(*(float(row[f"object_{a}"]) for a in _POSE_COLUMNS))
            opos, oquat = bullet_pose(obj_pose)
            p.resetBasePositionAndOrientation(self.body, opos, oquat, physicsClientId=client)
            self.recorder.target = obj_pose[:3, 3]
        else:
            self.recorder.target = tracker_T_wrist[:3, 3]
        self.recorder.capture(p, client, k)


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
    record : path or Recorder, optional
        GIF (or PNG frames, :class:`~synthesis.execution.Recorder`) of the replay, rendered
        with pybullet's TinyRenderer.
    gui : bool
        Show the pybullet window (headless with a warning when there is no display).
    every : int
        Retarget and render every ``every``-th tracker frame.

    Returns
    -------
    dict
        ``frames`` replayed, fingertip ``mean_error`` and ``max_error`` (m), ``q`` the
        retargeted joint trajectory (frames, n).

    Raises
    ------
    FileNotFoundError
        ``log_path`` does not exist.
    ValueError
        The log has no such trial, or is malformed (from :func:`learning.read_log`).
    """
    import pybullet

    from graspkb.synthesis.execution import Recorder
    from graspkb.synthesis.sim.scene import display_available

    path = Path(log_path)
    if not path.exists():
        raise FileNotFoundError(f"log not found: {path}")
    rows = _read_frames(path, trial)
    model = HandModel(hand)
    p = pybullet
    client = p.connect(p.GUI if display_available(gui) else p.DIRECT)
    recorder = record if isinstance(record, Recorder) else Recorder(record, every=1)
    errors, qs = [], []
    try:
        scene = _LogScene.load(p, client, model, _model_file(path, str(rows["object"].iloc[0])),
                               recorder)
        q = model.neutral_posture()
        for k, (_, r) in enumerate(rows.iloc[::max(int(every), 1)].iterrows()):
            tracker_T_wrist = _pose(*(float(r[f"wrist_{a}"]) for a in _POSE_COLUMNS))
            tips = np.array([[r[f"{f}_x"], r[f"{f}_y"], r[f"{f}_z"], 1.0] for f in FINGERS],
                            dtype=np.float64)
            hand_tips = (np.linalg.inv(tracker_T_wrist) @ tips.T).T[:, :3]
            q, err = retarget(model, hand_tips, q)
            qs.append(q)
            errors.append(err)
            scene.show(k, q, tracker_T_wrist, r)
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
    record: Any = None,
    gui: bool = False,
    allow_outside: bool = False,
) -> list[Any]:
    """Re-execute (and record) the attempts of an execution result.

    The same grasps, in the same order, are executed again (every attempt, successes
    included) on the result's object (or ``obj``), by the hand that executed them (an
    older result, which does not say: its grasp list's hand, else the right), with the
    result's seed. A result of ``graspkb execute --json`` holds what it executed (each
    attempt's poses, the object frame and its superquadrics); an older one names its grasp
    list, which is read instead and refused when it no longer holds the executed grasps.
    A cloud is built from those superquadrics, so the cloud file must still be the one
    they were fitted to (its recorded hash, or its points on their surfaces).

    The files the result names (its object, its grasp list) are looked for in the
    result's folder only, and a name leading out of it is refused, unless
    ``allow_outside`` (:func:`synthesis.formats.documents.document_path`).

    Parameters
    ----------
    result_path : str or Path
        The execution result (``graspkb execute --json``).
    obj : str, optional
        The object to replay on instead of the result's (a cloud, a mesh, a URDF or a
        bundled object's name).
    record : str, Path or Recorder, optional
        GIF (or PNG frames) of the replay.
    gui : bool
        Show the pybullet window.
    allow_outside : bool
        Accept files the result names outside its own folder.

    Returns
    -------
    list of synthesis.execution.Attempt
        One per attempt replayed, in the result's order.

    Raises
    ------
    ValueError
        A malformed result, a grasp list that changed since, a file named outside the
        result's folder, or a cloud ``obj`` other than the one the grasps were computed on.
    """
    from graspkb.synthesis.execution import check_cloud_matches, execute
    from graspkb.synthesis.plans import is_physical

    path = Path(result_path)
    doc = read_result(path)
    with document_errors(path, "execution result"):
        plan = replay_plan(doc, path, obj, allow_outside)
    grasps, world_T_object, stored, listed, hand, seed, target = plan
    source = Path(str(target))
    model = stored
    if source.is_file() and not is_physical(source) and stored is not None:
        other = obj is not None and str(obj) != str(doc.get("object"))
        if other or doc.get("object_sha256") is not None:
            known = (doc.get("object_points"), doc.get("object_sha256"), doc.get("scale"))
            try:
                check_cloud_matches(source, stored, listed or str(source), what=path.name,
                                    n_points=known[0], sha256=known[1], scale=known[2])
            except ValueError as exc:
                if obj is not None or " is not the cloud " in str(exc):
                    raise
                # a cloud the result named: the reader's words may quote that file
                raise ValueError(f"{path}: the cloud it names cannot be read as a point "
                                 "cloud; pass --object CLOUD") from None
        target, model = stored, None  # a cloud: the superquadrics the grasps were run on
    return execute(grasps, target, world_T_object=world_T_object, model=model,
                   hand=hand, seed=seed, record=record, gui=gui, stop_on_success=False)


class ReplayPlan(NamedTuple):
    """What an execution result asks to replay (:func:`replay_plan`)."""

    grasps: list[Any]
    world_T_object: NDArray[np.float64]  # (4, 4), the grasps' object frame in the world
    stored: Any                          # the decomposition the grasps were run on, or None
    listed: str | None                   # the cloud its grasp list names (messages only)
    hand: str
    seed: int
    target: Any                          # the object: a file, ``obj`` or a bundled name


def replay_plan(doc: dict[str, Any], path: Path, obj: Any, allow_outside: bool
                ) -> ReplayPlan:
    """What the result ``doc`` read from ``path`` asks to replay (:class:`ReplayPlan`).

    The object is ``obj`` when given, else the file the result names (found in its
    folder), or a bundled object's name.

    Parameters
    ----------
    doc : dict
        The parsed execution result (:func:`synthesis.formats.result.read_result`).
    path : Path
        Its file: the folder where the files it names are looked for.
    obj : object or None
        The object to replay on instead of the result's.
    allow_outside : bool
        Accept files named outside the result's folder.

    Returns
    -------
    ReplayPlan
        The grasps, ``world_T_object`` (4, 4, metres), the stored decomposition, the hand,
        the seed and the object.

    Raises
    ------
    ValueError
        No replayable attempt, a grasp list that changed since, or a file named outside
        the result's folder without ``allow_outside``.
    """
    attempts = check_replayable(doc, path)
    seed = doc.get("seed", 0)
    listed_hand = None
    if all("object_T_grasp" in a for a in attempts):
        grasps, world_T_object, stored = _recorded_grasps(doc, attempts, path)
        listed = None
    else:
        grasps, world_T_object, stored, listed, listed_hand = _listed_grasps(
            doc, attempts, path, allow_outside)
    hand = _result_hand(doc, path, listed_hand, allow_outside)
    target = obj if obj is not None else _named_object(doc, path, allow_outside)
    return ReplayPlan(grasps, world_T_object, stored, listed, hand, seed, target)


def _named_object(doc: dict[str, Any], path: Path, allow_outside: bool) -> str:
    """The object a result was executed on: a bundled object's name, or a file in the
    result's folder (anywhere with ``allow_outside``)."""
    target = doc.get("object")
    if target is None:
        raise ValueError(f"{path} does not name its object; pass --object")
    if not isinstance(target, str) or not target:
        raise ValueError(f"{path}: \"object\" must be the object's file or bundled name; "
                         "pass --object")
    beside = path.parent / target
    if _is_bundled_name(target) and not beside.exists():
        return target
    source = document_path(target, path, allow_outside=allow_outside, what="object")
    if not source.exists():
        raise FileNotFoundError(f"{path} was executed on an object file that is not in its "
                                "folder; pass --object CLOUD_OR_OBJECT")
    return str(source)


def _result_hand(doc: dict[str, Any], path: Path, listed: str | None,
                 allow_outside: bool = False) -> str:
    """The hand that executed: the result's, else (a result written before it recorded
    the hand) its grasp list's (``listed``, or read from the list it names), else right."""
    hand = doc.get("hand")
    if hand is None and listed is None and doc.get("grasps"):
        try:
            listed = _grasp_list_of(doc, path, allow_outside)[1].get("hand")
        except (OSError, ValueError) as exc:  # gone or changed: the default hand
            log.warning("%s records no hand and its grasp list cannot say (%s): replaying "
                        "with the right hand", path.name, exc)
    return hand if hand is not None else listed or "right"  # (the schema's: right or left)


def _recorded_grasps(doc: dict[str, Any], attempts: list[dict[str, Any]], path: Path
                     ) -> tuple[list[Any], Any, Any]:
    """The grasps a result holds: each attempt's poses, its frame and superquadrics."""
    from graspkb.synthesis.execution import GraspSpec, model_from_grasp_list
    from graspkb.synthesis.sim.spec import check_pose

    if "world_T_object" not in doc:
        raise ValueError(f"{path}: its attempts hold poses but it lacks \"world_T_object\" "
                         "(the grasps' object frame); re-run graspkb execute --json")
    try:
        grasps = [GraspSpec.from_any(a, a["rank"]) for a in attempts]
        stored = model_from_grasp_list({"object": doc.get("model"),
                                        "world_T_object": doc["world_T_object"]}, '"model"')
        world_T_object = check_pose(doc["world_T_object"], "world_T_object")
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    return grasps, world_T_object, stored


def _grasp_list_of(doc: dict[str, Any], path: Path, allow_outside: bool = False
                   ) -> tuple[Path, dict[str, Any]]:
    """The grasp list an execution result names (in the result's folder, anywhere with
    ``allow_outside``), read."""
    from graspkb.synthesis.formats.grasp_list import read_grasp_list

    grasps_path = document_path(doc["grasps"], path, allow_outside=allow_outside,
                                what="grasp list")
    return grasps_path, read_grasp_list(grasps_path)


def _listed_grasps(doc: dict[str, Any], attempts: list[dict[str, Any]], path: Path,
                   allow_outside: bool = False
                   ) -> tuple[list[Any], Any, Any, str | None, str | None]:
    """An older result's grasps, from the grasp list it names, which must still hold
    them: the same file (its hash, when recorded) or the same grasp at every rank. Also
    the cloud and the hand the list names."""
    from graspkb.kb.files import file_sha256
    from graspkb.synthesis.execution import model_from_grasp_list

    if not doc.get("grasps"):
        raise ValueError(f"{path} neither holds its grasps' poses nor names its grasp list; "
                         "re-run `graspkb execute ... --json RESULT.json`")
    grasps_path, data = _grasp_list_of(doc, path, allow_outside)
    recorded = doc.get("grasps_sha256")
    if recorded and file_sha256(grasps_path) != recorded:
        raise ValueError(f"{grasps_path} changed since {path.name} was executed (its hash "
                         "differs): the executed grasps cannot be replayed from it")
    by_rank = {g.rank: g for g in data["grasps"]}
    grasps = []
    for a in attempts:
        g = by_rank.get(a["rank"])
        now = None if g is None else (g.grasp, g.approach, g.part, g.variant)
        then = (a["grasp"], a.get("approach"), a.get("part"), a.get("variant"))
        if now != then:
            raise ValueError(f"{grasps_path} changed since {path.name} was executed: rank "
                             f"{a['rank']} was {_describe(then)}, is now "
                             f"{_describe(now) if now else 'missing'}")
        grasps.append(g)
    cloud = None
    if isinstance(data.get("cloud"), str):  # for the messages only: where the list says
        try:
            cloud = str(document_path(data["cloud"], grasps_path, what="cloud"))
        except ValueError:
            cloud = None
    stored = model_from_grasp_list(data, f'{grasps_path}: "object"')
    return grasps, data["world_T_object"], stored, cloud, data.get("hand")


def _describe(key: tuple) -> str:
    grasp, approach, part, variant = key
    side = f"/{variant}" if variant else ""
    return f"{grasp} {approach}{side} on {part}"


def _is_bundled_name(name: str) -> bool:
    """Whether ``name`` is a bundled object's name (``datasets.OBJECTS``), not a file."""
    from graspkb.datasets import OBJECTS

    return name in OBJECTS
