"""The whole car's configurations solved together: on threads (each through CasADi buffers of its
own) and in lockstep (each round's solves one mapped call), the curves are those solved one at a
time, to the last bit."""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np
import pytest

import suspopt
from suspopt.corners.hardpoints import flat_m
from suspopt.model.vehicle import vehicle_curve, vehicle_curves


def _table(curve):
    return np.column_stack([curve.ay_mps2, *curve.columns.values()])


def _same(a, b):
    assert np.array_equal(_table(a), _table(b), equal_nan=True)
    assert np.array_equal(a.converged, b.converged)
    assert np.array_equal(a.grip_limit_mps2, b.grip_limit_mps2, equal_nan=True)
    assert a.performance == b.performance and a.failures == b.failures and a.maximum_at == b.maximum_at


@pytest.fixture(scope="module")
def problem():
    return suspopt.load_problem("problems/thesis_vehicle.toml")


@pytest.fixture(scope="module")
def rows(problem):
    # 18 rows: enough for vehicle_curves to split them between 2 threads (8 a share at least)
    base = flat_m(problem.hardpoints_mm)
    return [base + 1e-3 * k * np.eye(len(base))[i] for k in (-4, -2, 4) for i in range(6)]


@pytest.mark.slow
def test_threads_solve_the_same_curves_as_one_thread(problem, rows):
    # each thread calls the compiled solves through its own CasADi buffers: shared ones would mix
    # two configurations' iterates, and the curves would differ from those solved one at a time
    serial = [vehicle_curve(problem, hp) for hp in rows[:6]]
    with ThreadPoolExecutor(2) as pool:
        threaded = list(pool.map(lambda hp: vehicle_curve(problem, hp), rows[:6] * 2))
    for k, curve in enumerate(threaded):
        _same(curve, serial[k % 6])


@pytest.mark.slow
@pytest.mark.parametrize("threads", [1, 2])
def test_lockstep_solves_the_same_curves_as_one_at_a_time(problem, rows, threads):
    # configurations that leave the lockstep at different rounds: a grid beyond the grip limit
    # (each curve fails at its own ay and its SPPs then fail or not), and the grip-limit grid
    beyond = replace(problem, load_case=replace(problem.load_case, ay_max_mps2=9.5, at_grip_limit=False))
    for p in (problem, beyond):
        together = vehicle_curves(p, np.array(rows), threads)
        assert len(together) == len(rows)
        for hp, curve in zip(rows, together, strict=True):
            _same(curve, vehicle_curve(p, hp))
    assert not all(c.converged.all() for c in vehicle_curves(beyond, np.array(rows), threads))
