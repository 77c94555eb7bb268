"""The whole car's configurations on threads: each thread calls the compiled solves through buffers of
its own, so the curves are those of one thread."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import suspopt
from suspopt.corners.hardpoints import flat_m
from suspopt.model.vehicle import vehicle_curve


@pytest.mark.slow
def test_threads_solve_the_same_curves_as_one_thread():
    # each thread calls the compiled solves through its own CasADi buffers: shared ones would mix
    # two configurations' iterates, and the curves would differ from those solved one at a time
    problem = suspopt.load_problem("problems/thesis_vehicle.toml")
    base = flat_m(problem.hardpoints_mm)
    rows = [base + 1e-3 * k * np.eye(len(base))[i] for k in (-4, 4) for i in range(3)]

    def columns(hp):
        curve = vehicle_curve(problem, hp)
        return np.column_stack([curve.ay_mps2, *curve.columns.values()]), curve.grip_limit_mps2

    serial = [columns(hp) for hp in rows]
    with ThreadPoolExecutor(2) as pool:
        threaded = list(pool.map(columns, rows * 2))
    for k, (table, grip) in enumerate(threaded):
        assert np.array_equal(table, serial[k % len(rows)][0], equal_nan=True)
        assert grip == serial[k % len(rows)][1]
