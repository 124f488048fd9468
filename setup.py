"""The one build step pyproject.toml cannot declare: a wheel carries the repository's shipped data.

`models/` (grippers, objects) and `configs/default.yaml` stay top-level folders of the repository,
the only copies anyone edits. Building a wheel copies them into the package as `simgrasp/_data/`,
where `simgrasp.fileio.models` looks first; an editable install and a source checkout have no
`_data/` and read the repository's folders directly.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
SHIPPED = ("models", "configs/default.yaml")  # repository paths, copied to simgrasp/_data/<same path>


class BuildPyWithData(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads the repository's own folders
        target = Path(self.build_lib) / "simgrasp" / "_data"
        shutil.rmtree(target, ignore_errors=True)  # nothing stale from an earlier build
        for rel in SHIPPED:
            src, dst = ROOT / rel, target / rel
            if not src.exists():
                raise FileNotFoundError(f"{src}: shipped data missing from the source tree")
            if src.is_dir():
                shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
            else:
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dst)


setup(cmdclass={"build_py": BuildPyWithData})
