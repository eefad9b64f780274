"""Mutated grasp lists, execution results and frame files: every reader accepts a
well-formed document or refuses it with a one-line ValueError (or OSError) naming the
file; no other exception escapes (issue 23).

The readers are called directly (no pybullet): :func:`read_grasp_list` with
:func:`synthesis.execution.model_from_grasp_list` (what ``execute --grasps`` reads),
:func:`synthesis.replay.read_result` with the replay's checks of it, and
:func:`load_frame`. A few cases go through ``main`` to check the command line's line.
"""

from __future__ import annotations

import copy
import json
import math
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from graspkb.synthesis.cli import main
from graspkb.synthesis.formats.documents import MAX_DOCUMENT_DEPTH, document_errors
from graspkb.synthesis.formats.frame import load_frame, save_frame
from graspkb.synthesis.formats.grasp_list import read_grasp_list

FUZZ = settings(derandomize=True, max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


@pytest.fixture(scope="module")
def documents(tmp_path_factory):
    """A grasp list queried on a bundled sample cloud, an execution result holding its
    first grasp's poses (as ``execute --json`` writes it, on the bundled mug) and a
    frame file, each as parsed JSON."""
    from graspkb.synthesis.experiments.default_kb import bundled_data_dir

    folder = tmp_path_factory.mktemp("documents")
    cloud = folder / "bottle.ply"
    shutil.copy(bundled_data_dir() / "samples" / "bottle_partial.ply", cloud)
    grasps = folder / "grasps.json"
    assert main(["query", str(cloud), "--top", "2", "--json", str(grasps)]) == 0
    grasp_list = json.loads(grasps.read_text())
    first = grasp_list["grasps"][0]
    model = {"parts": [{"region": p["region"], "superquadric": p["superquadric"]}
                       for p in grasp_list["object"]["parts"] if p.get("superquadric")]}
    result = {
        "graspkb": "execution-result", "version": 1, "task": None, "object": "mug",
        "grasps": None, "hand": "right", "success": True, "seed": 0,
        "world_T_object": grasp_list["world_T_object"], "model": model,
        "attempts": [{"rank": 1, "grasp": first["grasp"], "approach": first["approach"],
                      "part": first["part"], "variant": first["variant"],
                      "primitive": first["primitive"], "success": True,
                      "aperture": first["aperture"],
                      "object_T_grasp": first["object_T_grasp"],
                      "object_T_pregrasp": first["object_T_pregrasp"]}],
    }
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[2, 3] = 0.7
    frame = folder / "frame.json"
    save_frame(frame, T, [0, 0, 1, -0.7], str(cloud))
    return {"grasp list": grasp_list, "execution result": result,
            "frame file": json.loads(frame.read_text())}


def _read_grasp_list(path):
    from graspkb.synthesis.execution import model_from_grasp_list

    data = read_grasp_list(path)
    with document_errors(path, "grasp list"):  # as execute --grasps reads it
        model = model_from_grasp_list(data, f'{path}: "object"')
    _well_formed(data["grasps"], model)
    return data


def _well_formed(grasps, model):
    """What an accepted document holds: finite poses, finite positive superquadrics."""
    for g in grasps:
        assert np.isfinite(g.object_T_grasp).all() and np.isfinite(g.object_T_pregrasp).all()
    for part in [] if model is None else model.parts:
        sq = part.superquadric
        assert np.isfinite(sq.translation).all() and (np.asarray(sq.scale) > 0).all()
        assert np.isfinite(sq.scale).all() and np.isfinite(sq.rotation).all()


def _read_result(path):
    from graspkb.synthesis.formats.result import read_result
    from graspkb.synthesis.replay import replay_plan

    doc = read_result(path)
    with document_errors(path, "execution result"):  # as replay checks it
        grasps, world_T_object, stored, *_ = replay_plan(doc, path, None, False)
    assert np.isfinite(world_T_object).all()
    _well_formed(grasps, stored)
    return doc


READERS = {"grasp list": _read_grasp_list, "execution result": _read_result,
           "frame file": load_frame}


def _paths(value, prefix=()):
    """Every key path of a JSON value, the value itself first."""
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value[:3]):  # the first few of long lists
            yield from _paths(v, (*prefix, i))


def _nested(depth):
    value = [0.0]
    for _ in range(depth):
        value = [value]
    return value


WEIRD = st.one_of(
    st.sampled_from([None, True, False, 0, -1, 1, 1e308, -1e308, 1e-320, math.nan, math.inf,
                     -math.inf, 10 ** 400, -(10 ** 400), "", "x", "g99", "../../etc/passwd",
                     "/etc/passwd", [], {}, [[]], [None], {"parts": 3}, {"a1": "x"},
                     [[1.0] * 4] * 3, [[1.0] * 3] * 4, [[1.0, 0, 0, 0]] * 4,
                     np.eye(4).tolist(), (2 * np.eye(4)).tolist(),
                     [[math.nan] * 4] * 4, [[10 ** 400] * 4] * 4]),
    st.integers(min_value=-(10 ** 30), max_value=10 ** 30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
    st.lists(st.floats(allow_nan=True), max_size=5),
    st.integers(min_value=MAX_DOCUMENT_DEPTH - 2, max_value=MAX_DOCUMENT_DEPTH + 40
                ).map(_nested),
)


def _mutate(doc, path, action, value):
    """``doc`` with the value at ``path`` deleted, replaced by ``value`` or wrapped."""
    doc = copy.deepcopy(doc)
    if not path:
        return value if action != "wrap" else [doc]
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    key = path[-1]
    if action == "delete":
        del parent[key]
    elif action == "wrap":
        parent[key] = [parent[key]]
    elif action == "length" and isinstance(parent[key], list):
        parent[key] = parent[key][:-1] if len(parent[key]) > 1 else parent[key] * 5
    else:
        parent[key] = value
    return doc


def _check(kind, path):
    """The reader accepts the file, or refuses it in one line naming it."""
    try:
        READERS[kind](path)
    except (ValueError, OSError) as exc:
        message = str(exc)
        assert "\n" not in message, message
        assert path.name in message, message
        assert len(message) < 1000, message  # the longest: the 33 grasp types listed
        return "refused"
    return "accepted"


@pytest.mark.parametrize("kind", sorted(READERS))
def test_the_valid_documents_are_accepted(documents, tmp_path, kind):
    path = tmp_path / "doc.json"
    path.write_text(json.dumps(documents[kind]))
    assert _check(kind, path) == "accepted"


@pytest.mark.parametrize("kind", sorted(READERS))
@FUZZ
@given(data=st.data())
def test_mutated_documents_are_accepted_or_refused_in_one_line(documents, tmp_path, kind,
                                                               data):
    doc = documents[kind]
    paths = list(_paths(doc))
    path = data.draw(st.sampled_from(paths), label="path")
    action = data.draw(st.sampled_from(["delete", "replace", "wrap", "length"]),
                       label="action")
    value = data.draw(WEIRD, label="value")
    if action == "delete" and not path:
        action = "replace"
    mutated = _mutate(doc, path, action, value)
    out = tmp_path / "doc.json"
    out.write_text(json.dumps(mutated, allow_nan=True))
    _check(kind, out)


@pytest.mark.parametrize("kind", sorted(READERS))
@FUZZ
@given(data=st.data())
def test_damaged_bytes_are_refused_in_one_line(documents, tmp_path, kind, data):
    raw = json.dumps(documents[kind]).encode()
    cut = data.draw(st.integers(0, len(raw)), label="at")
    junk = data.draw(st.sampled_from([b"", b"\xff\xfe", b"\x80", b"\x00", b"[" * 5000,
                                      b"\xc3(", b"}", b'"\\ud800"']), label="junk")
    keep_tail = data.draw(st.booleans(), label="keep tail")
    damaged = raw[:cut] + junk + (raw[cut:] if keep_tail else b"")
    out = tmp_path / "doc.json"
    out.write_bytes(damaged)
    _check(kind, out)  # (bytes inside a string can leave a valid document)


@pytest.mark.parametrize("kind", sorted(READERS))
def test_deep_nesting_is_refused_naming_the_file(documents, tmp_path, kind):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ValueError, match=f"^{deep} is nested too deeply to be a graspkb"):
        READERS[kind](deep)
    parseable = tmp_path / "parseable.json"
    parseable.write_text(json.dumps({**documents[kind], "a": _nested(MAX_DOCUMENT_DEPTH)}))
    with pytest.raises(ValueError, match=f"^{parseable} nests lists or objects more than "
                                         f"{MAX_DOCUMENT_DEPTH} deep"):
        READERS[kind](parseable)


@pytest.mark.parametrize("argv", [
    ["execute", "mug", "--grasps", "{D}"],
    ["feedback", "{D}", "--kb", "{K}"],
    ["replay", "{D}"],
    ["query", "{C}", "--frame", "{D}", "--json", "{O}"],
])
def test_the_commands_refuse_deep_documents_in_one_line(tmp_path, capsys, argv):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    kb = tmp_path / "kb.sqlite"
    kb.write_bytes(b"")
    cloud = tmp_path / "c.ply"
    cloud.write_text("")
    argv = [a.replace("{D}", str(deep)).replace("{K}", str(kb)).replace("{C}", str(cloud))
            .replace("{O}", str(tmp_path / "out.json")) for a in argv]
    assert main(argv) == 2
    assert capsys.readouterr().err == (f"graspkb: error: {deep} is nested too deeply to be "
                                       f"a graspkb {_kind(argv[0])}\n")


def _kind(command):
    return {"execute": "grasp list", "feedback": "execution result",
            "replay": "execution result", "query": "frame file"}[command]


def test_a_grasp_list_with_a_number_beyond_float_range_is_one_line(documents, tmp_path,
                                                                   capsys):
    doc = copy.deepcopy(documents["grasp list"])
    doc["grasps"][0]["rank"] = 10 ** 400
    doc["grasps"][0]["score"] = 10 ** 400
    path = tmp_path / "g.json"
    path.write_text(json.dumps(doc))
    assert main(["execute", "mug", "--grasps", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == (f"graspkb: error: {path}: grasps[0] (rank {10 ** 400}): int too large to "
                   "convert to float\n")


def test_a_schema_error_is_one_short_line_naming_the_file_and_the_field():
    from graspkb.synthesis.formats.documents import validate

    frame = {"graspkb": "frame", "version": 1, "world_T_input": np.eye(4).tolist()}
    validate(frame, "frame", "f.json")  # the valid one passes
    with pytest.raises(ValueError) as exc:
        validate({**frame, "plane": "y" * 5000}, "frame", "f.json")
    # the value cut to 40 characters: its quote, 36 of its letters and "..."
    assert str(exc.value) == "f.json: plane: must be a list or null, got '" + "y" * 36 + "..."
    with pytest.raises(ValueError, match=r"^f\.json: world_T_input: must hold at least 4 "
                                         r"items, got 3$"):
        validate({**frame, "world_T_input": [[1.0] * 4] * 3}, "frame", "f.json")
    with pytest.raises(ValueError, match=r"^f\.json: world_T_input/2/1: must be a number, "
                                         r"got an object$"):  # a container is not echoed
        validate({**frame, "world_T_input": [[1.0] * 4, [1.0] * 4,
                                             [1.0, {"big": list(range(10 ** 4))}, 1.0, 1.0],
                                             [1.0] * 4]}, "frame", "f.json")
    with pytest.raises(ValueError, match=r'^f\.json: lacks "world_T_input"$'):
        validate({"graspkb": "frame", "version": 1}, "frame", "f.json")
    with pytest.raises(ValueError, match=r'^f\.json: version: must be 1, got 2$'):
        validate({**frame, "version": 2}, "frame", "f.json")
