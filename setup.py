"""Packaging: the repository's five folders install as the graspkb namespace.

``kb/`` becomes ``graspkb.kb``, ``decomposition/`` ``graspkb.decomposition`` and so on, so
that installing graspkb never writes a top-level ``kb``, ``datasets`` … over another
distribution's (``datasets`` is Hugging Face's). ``graspkb`` itself is an implicit namespace
package: it has no folder, and everything else lives in setup.cfg.
"""

from setuptools import find_packages, setup

FOLDERS = ("kb", "learning", "decomposition", "synthesis", "datasets")

packages = []
package_dir = {}
for folder in FOLDERS:
    package_dir[f"graspkb.{folder}"] = folder
    packages += [f"graspkb.{folder}"] + [f"graspkb.{folder}.{sub}" for sub in find_packages(folder)]

setup(packages=packages, package_dir=package_dir)
