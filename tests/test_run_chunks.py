"""fileio.jit.run_chunks: every item once, an error raised in the caller, and the batch kernels'
results independent of the thread count."""

from __future__ import annotations

import threading

import numba
import numpy as np
import pytest

from simgrasp.collision.sdf import boxes_reach_below, sdf_values
from simgrasp.fileio.jit import MIN_CHUNK, run_chunks
from simgrasp.gripper.placement import Boxes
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

    with pytest.raises(ValueError, match="run 4 failed"):
        run_chunks(call, 8, 1, threads=2)
    assert ended.is_set()
    assert threading.active_count() == 1  # no helper left running


def test_sdf_kernels_give_the_same_answers_on_one_and_on_two_threads(tmp_path):
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    sdf = build_sdf(mesh, 0.003, 0.02)
    rng = np.random.default_rng(3)
    points = rng.uniform(-0.06, 0.06, size=(5000, 3))
    k = 3000
    boxes = Boxes(centre=rng.uniform(-0.06, 0.06, size=(k, 3)),
                  rotation=np.broadcast_to(np.eye(3), (k, 3, 3)).copy(),
                  half=rng.uniform(0.002, 0.02, size=(k, 3)))
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        phi_1, below_1 = sdf_values(sdf, points), boxes_reach_below(sdf, boxes, 0.0, 0.001)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        phi_2, below_2 = sdf_values(sdf, points), boxes_reach_below(sdf, boxes, 0.0, 0.001)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(phi_1, phi_2) and np.array_equal(below_1, below_2)
    assert 0 < below_1.sum() < k  # some boxes reach into the sphere, some do not
    assert np.allclose(phi_1, np.linalg.norm(points, axis=1) - 0.04, atol=0.004)
