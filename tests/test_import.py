"""`import simgrasp` does no work; the kernel cache folder and MuJoCo's OpenGL are chosen where needed."""

from __future__ import annotations

import json
import os
import subprocess
import sys

PROBE = """
import json, os, sys
before = dict(os.environ)
{body}
print(json.dumps({{"changed": sorted(k for k in set(os.environ) | set(before) if os.environ.get(k) != before.get(k)),
                  "modules": sorted(m for m in sys.modules if m.startswith("simgrasp")),
                  "numba": "numba" in sys.modules, "mujoco": "mujoco" in sys.modules,
                  "gl": os.environ.get("MUJOCO_GL")}}))
"""


def probe(body: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", PROBE.format(body=body)], env=env, capture_output=True, text=True,
                         timeout=300, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_import_simgrasp_changes_nothing_and_imports_nothing_else():
    got = probe("import simgrasp")
    assert got == {"changed": [], "modules": ["simgrasp"], "numba": False, "mujoco": False, "gl": None}


def test_the_first_kernel_module_chooses_the_cache_folder():
    got = probe("import simgrasp.objects.sdf_kernel")
    assert got["changed"] == ["NUMBA_CACHE_DIR"] and got["numba"]


def test_the_command_line_chooses_mujocos_opengl_before_mujoco_is_imported():
    got = probe("from simgrasp.fileio.mujoco_gl import choose_mujoco_gl; choose_mujoco_gl(); import mujoco")
    if sys.platform.startswith("linux"):  # EGL where libEGL loads (CI installs it), else OSMesa, else unset
        assert got["gl"] in ("egl", "osmesa", None) and ("MUJOCO_GL" in got["changed"]) == (got["gl"] is not None)
        if os.environ.get("SIMGRASP_REQUIRE_RENDER") == "1":  # CI installs Mesa's EGL
            assert got["gl"] == "egl"
    late = probe("import mujoco; from simgrasp.fileio.mujoco_gl import choose_mujoco_gl; choose_mujoco_gl()")
    assert late["changed"] == [] and late["gl"] is None  # mujoco has read its choice: nothing to set any more
