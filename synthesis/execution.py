"""The former home of the simulation, now :mod:`graspkb.synthesis.sim` (issue 22).

Re-exports the names other modules still import from here (``synthesis.replay``,
``synthesis.commands.sim``, ``datasets.practice``, ``synthesis.__init__``'s lazy names),
so that they keep working until they import from :mod:`graspkb.synthesis.sim` directly;
new code imports from there. Nothing is defined here but the adapter of the old
``capture(p, client, step)`` below, which ``synthesis.replay`` still calls.
"""

from __future__ import annotations

from typing import Any

from graspkb.synthesis.sim.controller import grip_strength
from graspkb.synthesis.sim.objects import (
    SimObject,
    check_cloud_matches,
    load_object,
    object_from_model,
)
from graspkb.synthesis.sim.recorder import Recorder as _Recorder
from graspkb.synthesis.sim.result import Attempt, model_from_grasp_list, model_to_dict, result_json
from graspkb.synthesis.sim.runner import execute
from graspkb.synthesis.sim.spec import GraspSpec

__all__ = [
    "Attempt",
    "GraspSpec",
    "Recorder",
    "SimObject",
    "check_cloud_matches",
    "execute",
    "grip_strength",
    "load_object",
    "model_from_grasp_list",
    "model_to_dict",
    "object_from_model",
    "result_json",
]

class _BoundClient:
    """pybullet with one client id bound to every call, for the old ``capture(p, id, k)``."""

    def __init__(self, p: Any, client: int):
        self._p, self._client = p, client

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._p, name)
        if not callable(attr):
            return attr
        return lambda *args, **kwargs: attr(*args, physicsClientId=self._client, **kwargs)


class Recorder(_Recorder):
    """:class:`graspkb.synthesis.sim.recorder.Recorder` that also takes the old
    ``capture(p, client, step)`` of ``synthesis.replay``."""

    def capture(self, bullet: Any, client: Any, step: int | None = None) -> None:  # type: ignore[override]
        """``capture(bullet, step)``, or the old ``capture(pybullet, client id, step)``.

        Parameters
        ----------
        bullet : BulletClient or module
            The physics client, or the ``pybullet`` module (old form).
        client : int
            The physics step (new form), or the client id (old form).
        step : int, optional
            The physics step (old form).
        """
        if step is None:
            super().capture(bullet, client)
        else:
            super().capture(_BoundClient(bullet, client), step)
