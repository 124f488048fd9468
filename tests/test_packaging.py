"""Installed as a user installs it: the wheel carries the shipped data; the console script helps.

The wheel test builds the wheel from a copy of the source tree, installs it into a fresh virtual
environment (which sees the test environment's site-packages, so no dependency is downloaded) and runs a small
demo from another folder with an empty home folder. It compiles numba's kernels for the fresh
install, so it takes about a minute; `pytest -m "not wheel"` leaves it out.
"""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from simgrasp import __version__
from simgrasp.cli import main
from simgrasp.fileio.models import data_root, default_config_path, models_dir

ROOT = Path(__file__).resolve().parents[1]
BUILD_INPUTS = ("pyproject.toml", "README.md", "LICENSE", "simgrasp", "models", "configs")


def _clean_env(home: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("SIMGRASP_MODELS", "PYTHONPATH", "NUMBA_CACHE_DIR")}
    env["HOME"] = str(home)
    return env


def _run(argv: list[str], cwd: Path, env: dict[str, str], timeout: int = 600) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{argv}: exit {done.returncode}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done


def outer_site_dirs() -> list[str]:
    """The site-packages folders this interpreter imports its dependencies from: a venv's, a conda
    environment's or the system's, and the user's."""
    dirs = [*site.getsitepackages(), site.getusersitepackages()]
    return [d for d in dict.fromkeys(dirs) if Path(d).is_dir()]


def see_outer_dependencies(python: Path, cwd: Path, env: dict[str, str]) -> None:
    """Let the new venv of `python` import the test environment's dependencies (h5py, mujoco, ...)
    without installing them again: a .pth file in its site-packages lists this interpreter's
    site-packages folders. A plain path line adds a folder to sys.path without running the .pth files
    inside it, so the checkout's own editable install stays out and the wheel's copy is imported.
    (`venv --system-site-packages` would give the base interpreter's folders instead: inside a venv,
    not this one's.)"""
    purelib = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd,
                   env).stdout.strip()
    (Path(purelib) / "outer_environment.pth").write_text("\n".join(outer_site_dirs()) + "\n")


@pytest.mark.wheel
def test_the_wheel_installs_and_runs_the_demo_from_elsewhere(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in BUILD_INPUTS:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "_data"))
        else:
            shutil.copy2(path, src / name)
    env = _clean_env(tmp_path / "home")
    (tmp_path / "home").mkdir()
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "--wheel-dir", str(tmp_path / "dist"),
          str(src)], tmp_path, env)
    (wheel,) = (tmp_path / "dist").glob("simgrasp-*.whl")
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        assert zf.read("simgrasp/_data/configs/default.yaml") == (ROOT / "configs" / "default.yaml").read_bytes()
        assert zf.read("simgrasp/_data/models/objects/box/box.obj") == (ROOT / "models/objects/box/box.obj").read_bytes()
    shipped = {f"simgrasp/_data/{p.relative_to(ROOT).as_posix()}" for p in (ROOT / "models").rglob("*") if p.is_file()}
    assert shipped <= names

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], tmp_path, env)
    python = venv / "bin" / "python"
    see_outer_dependencies(python, tmp_path, env)
    _run([str(python), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", "--force-reinstall", str(wheel)],
         tmp_path, env)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    where = _run([str(python), "-c", "import simgrasp.fileio.models as m; print(m.models_dir()); "
                                     "print(m.default_config_path())"], elsewhere, env).stdout.split()
    site = venv / "lib"
    assert all(Path(p).is_relative_to(site) and Path(p).exists() for p in where), where
    simgrasp = str(venv / "bin" / "simgrasp")
    assert _run([simgrasp, "--version"], elsewhere, env).stdout.strip() == f"simgrasp {__version__}"
    demo = _run([simgrasp, "demo", "--objects", "box", "--grasps", "20", "--sim", "2", "--out", "run"], elsewhere, env)
    assert "demo: 1 objects" in demo.stdout and "agreement" in demo.stdout
    assert (elsewhere / "run" / "shards" / "shipped__box.h5").is_file()
    assert (elsewhere / "run" / "grasps" / "box_grasps.npy").is_file()


def test_a_source_checkout_reads_the_repository_folders():
    assert data_root() == ROOT
    assert models_dir() == ROOT / "models" and default_config_path() == ROOT / "configs" / "default.yaml"


def test_the_console_entry_exits_with_mains_code_and_leaves_the_collector_frozen(tmp_path):
    # run() is what `simgrasp` and `python -m simgrasp.cli` call: main's exit code (2 here, a missing
    # input), the console's collector thresholds, and every object frozen by the time the process exits
    script = ("import atexit, gc, sys\n"
              "from simgrasp import cli\n"
              "atexit.register(lambda: print('frozen', gc.get_freeze_count() > 0, 'thresholds', gc.get_threshold()))\n"
              "sys.argv = ['simgrasp', 'pairs', '--mesh', 'missing.ply', '--grasps', 'missing.npy', '--out', 'x.h5']\n"
              "cli.run()\n")
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("simgrasp: error:") and "missing.npy" in done.stderr
    assert done.stdout.strip() == "frozen True thresholds (2000, 10, 10)"
    assert not (tmp_path / "x.h5").exists()


def test_version_and_no_verb(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"simgrasp {__version__}"
    assert main([]) == 2
    err = capsys.readouterr().err
    for verb in ("sample", "pairs", "sim", "graspnet", "demo"):
        assert f"    {verb} " in err, err
    assert "required" not in err


def test_help_texts_say_what_the_options_take(monkeypatch):
    from simgrasp.cli import build_parser

    monkeypatch.setenv("COLUMNS", "400")  # no path broken over two lines
    parser = build_parser()
    verbs = parser._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    pairs = verbs["pairs"].format_help()
    assert "GraspNet object id" in " ".join(pairs.split()) and "0-based" not in pairs
    for verb in ("sample", "pairs", "demo"):
        text = " ".join(verbs[verb].format_help().split())
        assert "built-in defaults" in text and str(default_config_path()) in text
        assert "(defaults: configs/default.yaml)" not in text


def test_pyproject_lists_every_package():
    """The explicit package list of pyproject.toml (needed for the models/ mapping) misses none."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    tree = {".".join(p.relative_to(ROOT).parts[:-1]) for p in (ROOT / "simgrasp").rglob("__init__.py")}
    assert tree <= listed and listed - tree == {"simgrasp._data.models", "simgrasp._data.configs"}
