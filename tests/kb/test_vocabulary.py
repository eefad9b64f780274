import pytest

from graspkb.kb import vocabulary as v


def test_counts_match_design():
    assert len(v.PRIMITIVES) == 13
    assert len(v.GRASPS) == 33
    classes = [g.grasp_class for g in v.GRASPS]
    # TAXONOMY.md: Power 15, Intermediate 6, Precision 12.
    assert classes.count("power") == 15
    assert classes.count("intermediate") == 6
    assert classes.count("precision") == 12


def test_grasp_lookup_by_id_number_and_name():
    assert v.grasp("g27").name == "quadpod"
    assert v.grasp("quadpod").id == "g27"
    assert v.grasp("Precision_Sphere").number == 13
    assert v.grasp(31).name == "ring"
    assert v.grasp("g1").index == 0


def test_grasp_attributes_from_taxonomy():
    g17 = v.grasp("index finger extension")
    assert g17.opposition == "palm" and g17.vf2 == ("middle", "ring", "little")
    assert g17.vf3 == ("index",) and g17.thumb == "adducted"
    assert v.grasp("g7").vf2 == ("index", "middle", "ring")
    assert v.grasp("g16").opposition == "side"
    assert v.grasp("g15").fingers == ("index", "middle", "ring", "little")
    assert v.grasp("g24").fingers == ("thumb", "index")
    assert [g.id for g in v.GRASPS if g.disputed] == ["g18", "g20", "g25"]


def test_unknown_grasp_lists_valid_names():
    with pytest.raises(ValueError, match=r"unknown grasp type 'pinchy'.*g27 \(quadpod\)"):
        v.grasp("pinchy")
    with pytest.raises(ValueError, match=r"grasp number must be in 1\.\.33, got 34"):
        v.grasp(34)


def test_primitive_lookup_and_prototypes():
    assert v.primitive("rounded box").id == "rounded_box"
    assert v.primitive("double cone").id == "rounded_spinning_top"
    assert v.primitive("cylinder").eps == (0.1, 1.0)
    assert v.primitive(0).id == "box"
    assert [p.id for p in v.PRIMITIVES if p.concave] == [
        "star_spinning_top", "spherical_arch", "butterfly"]
    with pytest.raises(ValueError, match="unknown primitive 'blob'; valid primitives: box"):
        v.primitive("blob")


def test_tasks_regions_fingers():
    assert v.check_task("pick-pour") == "pick_pour"
    assert v.check_region("Top") == "top"
    assert len(v.FINGER_PAIRS) == 7
    with pytest.raises(ValueError, match="unknown task 'juggle'; valid tasks: pick_place"):
        v.check_task("juggle")
    with pytest.raises(ValueError, match="unknown approach 'below'; valid approaches: top, "
                                         "side$"):
        v.check_approach("below")
    with pytest.raises(ValueError, match="valid regions: top, middle, bottom, whole$"):
        v.check_region("handle")


def test_import_kb_is_light():
    import subprocess
    import sys

    code = "import sys, kb, decomposition, synthesis, learning, datasets; " \
           "print(any(m in sys.modules for m in ('pybullet', 'matplotlib', 'trimesh', 'sklearn')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
