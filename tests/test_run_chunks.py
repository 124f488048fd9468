"""fileio.jit.run_chunks: every item once, an error raised in the caller, and a kernel run on it
(the contact search) independent of the thread count."""

from __future__ import annotations

import threading

import numba
import numpy as np
import pytest

from simgrasp.fileio.jit import MIN_CHUNK, run_chunks
from simgrasp.forceclosure.contacts import find_contacts
from simgrasp.objects.sdf import build_sdf


@pytest.mark.parametrize("count, chunk, threads", [(0, None, 2), (1, None, 2), (63, None, 2), (1000, None, 2),
                                                   (1000, 7, 3), (1000, 1000, 2), (10, 3, 1), (5, 1, 8)])
def test_every_item_is_run_once_in_runs_of_chunk(count, chunk, threads):
    seen = np.zeros(count, dtype=np.int64)
    runs: list[tuple[int, int]] = []
    lock = threading.Lock()

    def call(start: int, stop: int) -> None:
        with lock:
            runs.append((start, stop))
        seen[start:stop] += 1

    run_chunks(call, count, chunk, threads)
    assert np.all(seen == 1)
    size = chunk if chunk is not None else max(MIN_CHUNK, -(-count // (4 * threads)))
    assert sorted(runs) == [(s, min(count, s + size)) for s in range(0, count, size)]


def test_the_calling_thread_and_threads_minus_one_helpers_take_the_runs():
    names: set[str] = set()
    lock = threading.Lock()
    barrier = threading.Barrier(3, timeout=10)

    def call(start: int, stop: int) -> None:
        with lock:
            names.add(threading.current_thread().name)
        if start < 3:  # the first three runs wait for each other: three threads must be running
            barrier.wait()

    run_chunks(call, 12, 1, threads=3)
    assert len(names) == 3 and threading.main_thread().name in names


def test_an_error_in_a_run_reaches_the_caller_after_the_other_threads_end():
    ended = threading.Event()

    def call(start: int, stop: int) -> None:
        if start == 4:
            raise ValueError("run 4 failed")
        if start == 0:
            ended.set()

    threads_before = threading.active_count()  # the suite's other threads (tqdm's monitor, say)
    with pytest.raises(ValueError, match="run 4 failed"):
        run_chunks(call, 8, 1, threads=2)
    assert ended.is_set()
    assert threading.active_count() == threads_before  # no helper left running


def test_the_contact_search_gives_the_same_contacts_on_one_and_on_two_threads():
    import trimesh

    from test_contacts_sdf import cylinder_grasps

    mesh = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=96)
    sdf = build_sdf(mesh, 0.002, 0.02)
    grasps = cylinder_grasps(np.random.default_rng(0), 300, 0.03, 0.1)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = find_contacts(grasps, sdf, tolerance=1e-4, chunk=128)  # 64 grasps a chunk, 16 jaws a run
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = find_contacts(grasps, sdf, tolerance=1e-4, chunk=128)
    finally:
        numba.set_num_threads(before)
    assert one.ok.all() and np.array_equal(one.ok, two.ok)
    assert np.array_equal(one.points, two.points) and np.array_equal(one.normals, two.normals)
    radial = np.linalg.norm(one.points[..., :2], axis=-1)
    assert np.allclose(radial, 0.03, atol=5e-4)  # on the cylinder's side


def test_no_run_starts_after_a_failure_or_an_interrupt_in_the_calling_thread():
    import time

    for failure in (ValueError, KeyboardInterrupt):
        started: list[int] = []
        lock = threading.Lock()

        def call(start: int, stop: int) -> None:
            with lock:
                started.append(start)
            if threading.current_thread() is threading.main_thread() and len(started) > 2:
                raise failure("stop here")
            time.sleep(0.005)

        with pytest.raises(failure):
            run_chunks(call, 200, 1, threads=2)
        assert len(started) < 20, (failure, len(started))  # not the 200 runs: the helper stopped too
