"""The simulation: executing grasps with the simulated hand in pybullet.

Modules, each importing only those above it in this list (and the hand model, the
planning formats and the core below the subpackage):

* :mod:`.spec` — :class:`GraspSpec`, what one attempt executes, read from a candidate or
  a JSON entry;
* :mod:`.scene` — :class:`Simulation`, the physics client and the world of one attempt;
* :mod:`.hulls`, :mod:`.objects` — :class:`SimObject` and what builds one (bundled object,
  URDF, mesh and its V-HACD, cloud, decomposition);
* :mod:`.recorder` — :class:`Recorder`, frames as PNGs or a GIF;
* :mod:`.result` — :class:`Attempt` and the execution-result document;
* :mod:`.controller` — an attempt's phases and the per-finger force control;
* :mod:`.attempt` — one attempt run and judged (criteria A and B, failure reasons);
* :mod:`.runner` — :func:`execute`, the ranked grasps until one lifts the object.
"""

from graspkb.kb._lazy import attach

_LAZY: dict[str, str] = {
    "Attempt": "graspkb.synthesis.sim.result",
    "GraspSpec": "graspkb.synthesis.sim.spec",
    "Recorder": "graspkb.synthesis.sim.recorder",
    "SimObject": "graspkb.synthesis.sim.objects",
    "Simulation": "graspkb.synthesis.sim.scene",
    "check_cloud_matches": "graspkb.synthesis.sim.objects",
    "execute": "graspkb.synthesis.sim.runner",
    "load_object": "graspkb.synthesis.sim.objects",
    "model_from_grasp_list": "graspkb.synthesis.sim.result",
    "model_to_dict": "graspkb.synthesis.sim.result",
    "object_from_model": "graspkb.synthesis.sim.objects",
    "result_json": "graspkb.synthesis.sim.result",
}

__getattr__, __dir__, __all__ = attach(__name__, _LAZY)
