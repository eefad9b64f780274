"""What one attempt executes: :class:`GraspSpec`, read from a candidate or a JSON entry.

The grasp list's entries and an execution result's attempts both carry a grasp's poses;
:meth:`GraspSpec.from_any` reads either (or a :class:`~synthesis.formats.grasp_list.GraspCandidate`)
and checks every field once, at this boundary, with a one-line error naming the grasp and
the field.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from graspkb.kb.vocabulary import grasp as grasp_type

__all__ = ["GraspSpec", "check_pose", "check_number"]


def check_number(value: Any, name: str) -> float | None:
    """A finite float of a JSON number (None stays None).

    Parameters
    ----------
    value : Any
        The JSON value (a length in m), or None.
    name : str
        The field's name, for the message.

    Returns
    -------
    float or None
        The value as a float, or None.

    Raises
    ------
    ValueError
        ``"<name>" must be a number (m)`` or ``must be finite``.
    """
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"\"{name}\" must be a number (m), got {value!r:.40}")
    if not np.isfinite(value):
        raise ValueError(f"\"{name}\" must be finite, got {value!r}")
    return float(value)


def check_pose(T: ArrayLike, name: str) -> NDArray[np.float64]:
    """A rigid pose as a (4, 4) float64 array.

    Parameters
    ----------
    T : array_like, shape (4, 4)
        Finite, with an orthonormal rotation block (to 1e-4: poses written to JSON and
        read back, or interpolated, pass).
    name : str
        What the errors call it.

    Returns
    -------
    ndarray, shape (4, 4)

    Raises
    ------
    KeyError
        ``T`` is None (the caller says which field is missing).
    ValueError
        Not numbers, not (4, 4) and finite, or not a rotation.
    """
    if T is None:
        raise KeyError(name)
    try:
        A = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (4, 4) pose of numbers, got {T!r:.60}") from None
    if A.shape != (4, 4) or not np.all(np.isfinite(A)):
        raise ValueError(f"{name} must be a finite (4, 4) pose, got shape {A.shape}")
    if not np.allclose(A[:3, :3].T @ A[:3, :3], np.eye(3), atol=1e-4):
        raise ValueError(f"{name} must have an orthonormal rotation block")
    return A


@dataclass(frozen=True, eq=False)
class GraspSpec:
    """The parts of a grasp candidate execution needs (from a GraspCandidate or JSON).

    Attributes
    ----------
    rank : int
        Rank in its list (1 = best).
    grasp : str
        Grasp type id (``"g3"``).
    object_T_pregrasp, object_T_grasp : ndarray, shape (4, 4)
        Hand-frame (wrist) poses in the candidate's object frame, metres.
    aperture : float
        Width of the part across the grasp (m); 0.05 when the entry gives none.
    approach, part, primitive, variant : str or None
        As in the grasp candidate.
    depth : float or None
        Palm centre to part centre along the approach (m).
    features : mapping of str to float or None
        The rank pool's context of the candidate.
    """

    rank: int
    grasp: str
    object_T_pregrasp: NDArray[np.float64]
    object_T_grasp: NDArray[np.float64]
    aperture: float
    approach: str | None = None
    part: str | None = None
    primitive: str | None = None
    variant: str | None = None
    depth: float | None = None
    features: Mapping[str, float] | None = None

    @classmethod
    def from_any(cls, item: Any, rank: int) -> GraspSpec:
        """From a GraspSpec, a GraspCandidate-like object or a grasp-list JSON dict.

        Parameters
        ----------
        item : GraspSpec, object with the attributes, or mapping
        rank : int
            Its position in the list (1-based), the rank when the entry gives none.

        Raises
        ------
        ValueError
            Naming the grasp and the field: a missing pose or grasp type, a pose that is
            not a finite rigid (4, 4), an ``aperture`` or ``depth`` that is not a finite
            number, a ``rank`` that is not an integer >= 1, a text field that is not text.
        """
        if isinstance(item, GraspSpec):
            return item
        get: Any = (item.get if isinstance(item, Mapping)
                    else (lambda k, d=None: getattr(item, k, d)))
        try:
            gid = grasp_type(get("grasp")).id
            pre = check_pose(get("object_T_pregrasp"), "object_T_pregrasp")
            final = check_pose(get("object_T_grasp"), "object_T_grasp")
        except (TypeError, KeyError) as exc:
            raise ValueError(f"grasp {rank} lacks grasp/object_T_pregrasp/object_T_grasp: "
                             f"{exc}") from None
        except ValueError as exc:
            raise ValueError(f"grasp {rank}: {exc}") from None
        try:
            listed, aperture = _rank(get("rank"), rank), _aperture(get("aperture"))
            text = _texts(get)
            depth = check_number(get("depth"), "depth")
            return cls(rank=listed, grasp=gid, object_T_pregrasp=pre, object_T_grasp=final,
                       aperture=aperture, depth=depth, features=_features(get("features")),
                       **text)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"grasp {rank}: {exc}") from None


def _rank(listed: Any, position: int) -> int:
    if listed is not None and (isinstance(listed, bool)
                               or not isinstance(listed, (int, np.integer)) or listed < 1):
        raise ValueError(f"\"rank\" must be an integer >= 1, got {listed!r:.40}")
    return int(listed or position)


def _aperture(value: Any) -> float:
    if isinstance(value, float) and np.isnan(value):
        value = None  # GraspCandidate's "not given"
    aperture = check_number(value, "aperture")
    if aperture is not None and aperture < 0:
        raise ValueError(f"\"aperture\" must be a width >= 0 (m), got {aperture:g}")
    return 0.05 if aperture is None else aperture


def _texts(get: Any) -> dict[str, str | None]:
    text = {k: get(k) for k in ("approach", "part", "primitive", "variant")}
    for k, v in text.items():
        if v is not None and not isinstance(v, str):
            raise ValueError(f"\"{k}\" must be text, got {v!r:.40}")
    return text


def _features(features: Any) -> dict[str, Any] | None:
    if not isinstance(features, Mapping) or not features:
        return None
    return {str(k): check_number(v, f"features.{k}") for k, v in features.items()}
