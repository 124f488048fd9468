"""Long work shows itself on a terminal's stderr, and nowhere else."""

from __future__ import annotations

import io

import numpy as np
import pytest
import trimesh

from simgrasp.cli import main
from simgrasp.demo import kernels
from simgrasp.fileio import progress
from simgrasp.objects.cache import cached


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def terminal(monkeypatch):
    """stderr is a terminal, progress allowed; put back as it was afterwards."""
    stream = Terminal()
    monkeypatch.setattr(progress, "_stderr", lambda: stream)
    monkeypatch.setitem(progress._state, "allowed", True)
    monkeypatch.setitem(progress._state, "open", "")
    return stream


def test_a_status_line_on_a_terminal_only(terminal, monkeypatch):
    with progress.status("building something"):
        pass
    assert terminal.getvalue().startswith("building something ...") and terminal.getvalue().endswith(" s\n")
    progress.set_enabled(False)  # --no-progress
    with progress.status("quiet"):
        pass
    assert "quiet" not in terminal.getvalue()
    progress.set_enabled(True)
    plain = io.StringIO()  # not a terminal: a pipe, a file, a test's capture
    monkeypatch.setattr(progress, "_stderr", lambda: plain)
    with progress.status("piped"):
        pass
    assert plain.getvalue() == ""


def test_a_nested_line_ends_the_open_one_first(terminal):
    with progress.status("outer"):
        with progress.status("inner"):
            pass
    lines = terminal.getvalue().splitlines()
    assert lines[0] == "outer ..." and lines[1].startswith("inner ... ") and lines[2].startswith("outer: ")


def test_a_cache_build_shows_itself_and_a_hit_does_not(terminal, tmp_path):
    def write(path, value):
        np.save(path.with_suffix(".npy"), value)
        path.with_suffix(".npy").rename(path)

    build = lambda: np.arange(3)  # noqa: E731
    read = lambda path: np.load(path)  # noqa: E731
    cached(tmp_path, "k", build, read, write, "building the thing")
    assert "building the thing ..." in terminal.getvalue()
    terminal.truncate(0)
    terminal.seek(0)
    cached(tmp_path, "k", build, read, write, "building the thing")
    assert terminal.getvalue() == ""


def test_sample_shows_the_sdf_build_and_the_sampling_unless_told_not_to(terminal, tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))  # an empty SDF cache
    trimesh.creation.box(extents=(0.05, 0.06, 0.08)).export(tmp_path / "b.obj")
    argv = ["sample", "--mesh", str(tmp_path / "b.obj"), "--grasps", "5", "--out", str(tmp_path / "g.npy")]
    assert main(argv + ["--no-progress"]) == 0
    assert terminal.getvalue() == ""
    monkeypatch.setenv("HOME", str(tmp_path / "home2"))
    assert main(argv) == 0
    shown = terminal.getvalue()
    assert "building the SDF of b (2 mm grid, cached afterwards) ..." in shown and "sampling b" in shown


def test_the_first_compilation_gets_one_status_line(terminal, monkeypatch):
    calls = []
    monkeypatch.setattr(kernels, "kernels_to_compile", lambda stages: ["forceclosure.fast._decide_chunk"])
    monkeypatch.setattr(kernels, "compile_kernels", lambda names: calls.append(names))
    kernels.compile_kernels_visibly()
    shown = terminal.getvalue()
    assert calls == [["forceclosure.fast._decide_chunk"]] and shown.startswith("compiling kernels (first-order decision), once per install (numba, about ")
    seconds = int(shown.split("about ")[1].split(" s)")[0])
    assert 5 <= seconds <= kernels.COMPILE_LOOPS["forceclosure.fast._decide_chunk"] * 1.0  # at most 1 s a loop
    monkeypatch.setattr(kernels, "kernels_to_compile", lambda stages: [])
    kernels.compile_kernels_visibly()
    assert len(calls) == 1  # compiled already: nothing to say, nothing to do


def test_without_progress_the_kernels_still_compile_before_the_run(monkeypatch):
    calls = []
    monkeypatch.setattr(progress, "enabled", lambda: False)
    monkeypatch.setattr(kernels, "kernels_to_compile", lambda stages: ["forceclosure.fast._decide_chunk"])
    monkeypatch.setattr(kernels, "compile_kernels", lambda names: calls.append(names))
    kernels.compile_kernels_visibly()
    assert calls == [["forceclosure.fast._decide_chunk"]]  # so that a run's workers do not each compile them


def test_the_k_star_kernel_compiles_in_a_second_process_beside_the_others(monkeypatch):
    started, ran = [], []

    class Child:
        exitcode = 0

        def wait(self) -> int:
            ran.append("join")
            return self.exitcode

    monkeypatch.setattr(kernels, "_start_k_star", lambda: started.append(1) or Child())
    monkeypatch.setattr(kernels, "_compile_pipeline", lambda k_star, decide: ran.append(("pipeline", k_star, decide)))
    monkeypatch.setattr(kernels, "_compile_k_star", lambda: ran.append("k* here"))
    monkeypatch.setattr("simgrasp.sim.check_kernels.warm_up", lambda: ran.append("sim"))
    monkeypatch.setattr(kernels.os, "cpu_count", lambda: 2)
    kernels.compile_kernels()
    assert len(started) == 1  # the k* kernel, in a second process
    assert ran == ["sim", ("pipeline", False, True), "join"]  # the pipeline here uses the reference solver
    Child.exitcode = 1  # the second process failed: this one compiles k* after the others
    ran.clear()
    kernels.compile_kernels()
    assert ran == ["sim", ("pipeline", False, True), "join", "k* here"]
    ran.clear()
    kernels.compile_kernels(apart=False)  # one after the other, in this process (bench_cold times each)
    assert ran == ["sim", ("pipeline", True, True)]
    ran.clear()
    kernels.compile_kernels(["collision.sdf._boxes_below", "forceclosure.contacts._face_search"])
    assert ran == [("pipeline", False, False)]  # `sample`: no k*, no first-order decision, no second process
    monkeypatch.setattr(kernels.os, "cpu_count", lambda: 1)
    ran.clear()
    kernels.compile_kernels()
    assert ran == ["sim", ("pipeline", True, True)]  # one core: nothing to gain from a second process


def test_the_estimate_counts_the_k_star_kernel_beside_the_others(monkeypatch):
    monkeypatch.setattr(kernels, "loop_seconds", lambda: 0.1)
    both = [kernels.K_STAR, "collision.pairs._pairs_collide"]
    monkeypatch.setattr(kernels.os, "cpu_count", lambda: 2)
    apart = kernels.compile_note(both)
    monkeypatch.setattr(kernels.os, "cpu_count", lambda: 1)
    serial = kernels.compile_note(both)
    loops = kernels.COMPILE_LOOPS
    assert f"about {round(0.1 * loops[kernels.K_STAR], -1):.0f} s" in apart
    assert f"about {round(0.1 * (loops[kernels.K_STAR] + loops['collision.pairs._pairs_collide']), -1):.0f} s" in serial


def test_a_failing_compile_takes_the_k_star_process_with_it(monkeypatch):
    killed = []

    class Child:
        def kill(self) -> None:
            killed.append(1)

        def wait(self) -> int:
            return -9

    def failing(k_star: bool, decide: bool) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(kernels, "_start_k_star", Child)
    monkeypatch.setattr(kernels, "_compile_pipeline", failing)
    monkeypatch.setattr(kernels.os, "cpu_count", lambda: 2)
    with pytest.raises(KeyboardInterrupt):
        kernels.compile_kernels([kernels.K_STAR, "collision.pairs._pairs_collide"])
    assert killed == [1]


def test_the_k_star_process_starts_on_this_module_path(monkeypatch):
    """The second process's interpreter finds this simgrasp (the real one compiles for a minute: here
    it only imports the module its program names, and says where from)."""
    monkeypatch.setattr(kernels, "K_STAR_PROCESS", "import sys, simgrasp.demo.kernels as k; sys.exit(0 if "
                        f"k.__file__ == {kernels.__file__!r} else 3)")
    child = kernels._start_k_star()
    assert child is not None and child.wait() == 0


def test_the_hand_made_k_star_problem_has_the_pipelines_types():
    """The second process compiles k* on a problem of its own: were its argument types not the
    pipeline's, the run would compile a second version (the whole point lost)."""
    from simgrasp.forceclosure.fast import _quality_chunk

    kernels._compile_pipeline(k_star=True, decide=False)  # the pipeline's own call (compiled or cached)
    kernels._compile_k_star()
    assert len(_quality_chunk.signatures) == 1


def test_the_warm_up_reaches_every_entry_kernel():
    assert set(kernels.COMPILE_LOOPS) == set(kernels.entry_kernels())  # each with its share of the estimate
    kernels.compile_kernels()
    assert all(k.signatures for k in kernels.entry_kernels().values())
    assert kernels.kernels_to_compile() == []
