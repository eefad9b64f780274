"""Every public function and class of graspkb has a numpydoc docstring.

Public means named in its module's ``__all__`` and defined there. A function that takes
parameters documents them in a ``Parameters`` section; a class documents itself (its
fields in ``Parameters`` or ``Attributes`` where it has any).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

FOLDERS = ("kb", "learning", "decomposition", "synthesis", "datasets")


def _public() -> list[tuple[str, object]]:
    found = []
    for folder in FOLDERS:
        package = importlib.import_module(f"graspkb.{folder}")
        for info in pkgutil.walk_packages(package.__path__, prefix=f"graspkb.{folder}."):
            module = importlib.import_module(info.name)
            for name in getattr(module, "__all__", ()):
                obj = getattr(module, name, None)
                if (inspect.isfunction(obj) or inspect.isclass(obj)) \
                        and getattr(obj, "__module__", None) == module.__name__:
                    found.append((f"{module.__name__}.{name}", obj))
    return found


def _missing(obj: object) -> str | None:
    doc = inspect.getdoc(obj) or ""
    if not doc.strip():
        return "no docstring"
    if inspect.isfunction(obj):
        params = [p for p in inspect.signature(obj).parameters if p not in ("self", "cls")]
        if params and "Parameters\n----------" not in doc:
            return f"no Parameters section for {', '.join(params)}"
    return None


def test_every_public_name_is_documented():
    missing = [f"{name}: {why}" for name, obj in _public() if (why := _missing(obj))]
    assert not missing, "\n".join(missing)


def test_the_check_sees_a_missing_section():
    def documented(x):
        """Summary.

        Parameters
        ----------
        x : float
            Metres.
        """

    def undocumented(x):
        """Summary only."""

    assert _missing(documented) is None
    assert _missing(undocumented) == "no Parameters section for x"
    assert _missing(lambda: None) == "no docstring"
