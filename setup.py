"""Ship the repository's ``hardware/`` and ``config/`` folders inside the package.

In a clone they stay where the documented layout puts them (editable in place; the
package finds them beside itself). A wheel or an sdist-built wheel gets a copy under
``tankctl/data/``, read with importlib.resources (tankctl.config.files.shipped_dir).
Everything else about the package is in pyproject.toml.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
SHIPPED = ("hardware", "config")


class build_py_with_data(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads the clone's own folders
        target = Path(self.build_lib) / "tankctl" / "data"
        for folder in SHIPPED:
            dest = target / folder
            if dest.exists():
                shutil.rmtree(dest)
            shutil.copytree(
                HERE / folder, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc")
            )


setup(cmdclass={"build_py": build_py_with_data})
