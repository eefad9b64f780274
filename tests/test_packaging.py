"""graspkb installs under one name: beside another distribution's top-level ``datasets``.

Hugging Face's ``datasets`` is one of the most installed distributions on PyPI, and
``kb``, ``learning`` and ``synthesis`` are taken too. The wheel built from this tree must
hold nothing outside ``graspkb/`` (and its ``.dist-info``), and installed into one folder
with a distribution whose top-level package is ``datasets`` both must import.
"""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _pip(*args: str, cwd: Path | None = None) -> None:
    out = subprocess.run([sys.executable, "-m", "pip", *args, "--quiet", "--no-deps",
                          "--no-build-isolation", "--no-index", "--disable-pip-version-check"],
                         cwd=cwd, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    # --no-build-isolation: built with this environment's setuptools (a test extra), offline
    out = tmp_path_factory.mktemp("wheel")
    _pip("wheel", "-w", str(out), str(REPO))
    (path,) = out.glob("graspkb-*.whl")
    return path


def test_the_wheel_holds_only_the_graspkb_namespace(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {name.split("/")[0] for name in names}
    assert tops == {"graspkb", f"{wheel.name.split('-')[0]}-{wheel.name.split('-')[1]}.dist-info"}
    for folder in ("kb", "learning", "decomposition", "synthesis", "datasets"):
        assert f"graspkb/{folder}/__init__.py" in names
    assert "graspkb/datasets/data/default_kb.sqlite" in names
    assert "graspkb/__init__.py" not in names  # an implicit namespace package


def test_graspkb_and_a_top_level_datasets_import_side_by_side(wheel, tmp_path):
    dummy = tmp_path / "dummy"
    (dummy / "datasets").mkdir(parents=True)
    (dummy / "datasets" / "__init__.py").write_text("WHO = 'the other datasets'\n")
    (dummy / "pyproject.toml").write_text(
        '[build-system]\nrequires = ["setuptools"]\nbuild-backend = "setuptools.build_meta"\n'
        '[project]\nname = "datasets"\nversion = "9.9"\n'
        '[tool.setuptools]\npackages = ["datasets"]\n')
    site = tmp_path / "site"
    _pip("install", "--target", str(site), str(wheel))
    _pip("install", "--target", str(site), str(dummy))
    code = ("import datasets, graspkb.datasets as g, graspkb.kb.vocabulary as v; "
            "from graspkb.kb import KnowledgeBase; "
            "print(datasets.WHO); print(g.__file__); print(len(v.GRASP_IDS)); "
            "print(KnowledgeBase.open().path.is_file())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"}, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    who, where, grasps, bundled_kb = out.stdout.splitlines()
    assert who == "the other datasets"
    assert where.startswith(str(site))  # the installed copy, not this source tree
    assert grasps == "33"
    assert bundled_kb == "True"  # the bundled KB is found inside graspkb.datasets
