"""The pure helpers of scripts/bench_transfer.py (k* bins, agreement counting, threshold mass); no simulation."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from simgrasp.sim.outcomes import DROPPED, HELD, NOT_RUN, SIM_ERROR

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench_transfer.py"


@pytest.fixture(scope="module")
def bench():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("bench_transfer", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_k_bins_edges(bench) -> None:  # type: ignore[no-untyped-def]
    k = np.array([0.0, 1e-3, 0.0011, 5.0, 5.0001, 9.999, 10.0, 14.99, 15.0, 19.99, 20.0, 1e6, np.nan, -0.5])
    assert bench.k_bin(k).tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, -1, 0]
    assert [b[0] for b in bench.BINS] == ["k* = 0", "(0, 5]", "(5, 10)", "[10, 15)", "[15, 20)", ">= 20"]


def test_agreement_sim_error_apart(bench) -> None:  # type: ignore[no-untyped-def]
    displaced = 6  # any code but held and sim error is not held, known to the table or not
    passed = np.array([True, True, True, False, False, False, True, False, True])
    outcome = np.array([HELD, DROPPED, SIM_ERROR, DROPPED, displaced, HELD, 42, SIM_ERROR, NOT_RUN])
    c = bench.agreement_counts(passed, outcome)
    assert c == {"trials": 8, "n": 6, "agree": 3, "tp": 1, "fp": 2, "fn": 1, "tn": 2, "sim_errors": 2}


def test_hold_by_bin_excludes_sim_errors(bench) -> None:  # type: ignore[no-untyped-def]
    q = np.array([0.0, 3.0, 3.0, 12.0, 12.0, 25.0, np.nan])
    o = np.array([DROPPED, HELD, SIM_ERROR, HELD, 5, HELD, HELD])
    assert bench.hold_by_bin(q, o, HELD, SIM_ERROR, NOT_RUN) == [(0, 1), (1, 1), (0, 0), (1, 2), (0, 0), (1, 1)]


def test_threshold_mass(bench) -> None:  # type: ignore[no-untyped-def]
    assert bench.threshold_mass(0.2, np.array([6.0, 24.0, np.nan, 30.0])) == pytest.approx(0.2 * 24.0 / 12.0)
    assert bench.threshold_mass(0.2, np.array([0.0, 0.0, 5.0])) is None
    assert bench.threshold_mass(0.2, np.array([np.nan])) is None


def test_rate_text(bench) -> None:  # type: ignore[no-untyped-def]
    assert bench.rate_text(0, 0) == "-"
    assert bench.rate_text(3, 3).startswith("100 % [") and bench.rate_text(3, 3).endswith("100] (3/3)")


def test_spares_are_each_familys_next_objects_beyond_count(bench) -> None:  # type: ignore[no-untyped-def]
    import argparse

    from simgrasp.objects.procedural import FAMILIES

    args = argparse.Namespace(seed=3, count=9, objects=None, families=None)
    spares = bench.spare_objects(args)
    assert sorted(spares) == sorted(FAMILIES)
    for family, items in spares.items():
        assert len(items) == bench.SPARE_ROUNDS
        assert all(i >= args.count and o.family == family for i, o in items)
        assert [i for i, _ in items] == sorted(i for i, _ in items)
    # the first spare of the second family is index 9 (round-robin), the family's second object
    assert spares[FAMILIES[1]][0][0] == 9 and spares[FAMILIES[1]][0][1].name == f"{FAMILIES[1]}_01"
    assert bench.spare_objects(argparse.Namespace(seed=3, count=9, objects="wedge_00", families=None)) == {}
