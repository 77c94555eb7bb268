"""The whole car's compiled solves called through ctypes (the GIL released): the same numbers as
CasADi's own call of the same binary, and the same curves from threads as from one thread."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import suspopt
from suspopt.core import maths as m
from suspopt.corners.hardpoints import flat_m
from suspopt.model.vehicle import graph_for, vehicle_curve


def test_c_buffer_evaluates_the_binary_as_casadi_does(tmp_path):
    x = m.msym("x", 3)
    fn = m.Function("tiny", [x], [m.vertcat(m.sin(x[0]) * x[1], x[2] ** 2, m.dot(x, x))])
    libs = m.compile_libraries([fn], tmp_path)
    if libs is None:
        pytest.skip("no C compiler")
    arg, out, evaluate = m.c_buffer(libs[0], "tiny", 3, 3)
    for value in ([0.5, 2.0, -3.0], [1.0, -1.0, 0.25]):
        arg[:] = value
        evaluate()
        a, b, c = value
        # by hand, and CasADi's virtual machine on the symbolic function
        assert out.tolist() == pytest.approx([np.sin(a) * b, c * c, a * a + b * b + c * c], rel=1e-15)
        assert np.array_equal(out, m.to_numpy(fn(value)).ravel())


@pytest.mark.slow
def test_threads_solve_the_same_curves_as_one_thread():
    # each thread calls the binaries through its own arrays and work vectors: shared ones would mix
    # two configurations' iterates, and the curves would differ from those solved one at a time
    problem = suspopt.load_problem("problems/thesis_vehicle.toml")
    graph = graph_for(problem)
    if graph._libraries is None:
        pytest.skip("no C compiler")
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
