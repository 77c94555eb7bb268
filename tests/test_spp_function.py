"""The chain offsets -> SPPs as one CasADi Function: equal to the batch path, and its AD
derivative equals the envelope/implicit-function formulas of the local sensitivities."""

import numpy as np
import pytest

from suspopt import evaluate
from suspopt.core import maths as m
from suspopt.corners.hardpoints import ALL_OFFSETS
from suspopt.model.performance import PERFORMANCE, evaluate_batch, spp_function
from suspopt.studies.sensitivity import local_sensitivities


@pytest.fixture(scope="module")
def spp(engine):
    return spp_function(engine)


def test_mapped_function_equals_the_batch_path(spp, engine, hp):
    rng = np.random.default_rng(5)
    rows = hp + rng.uniform(-0.01, 0.01, (6, 24))
    batch = evaluate_batch(engine, rows)
    guess = np.full((1, len(rows)), 7.0)
    values, residual = spp.map(len(rows), "thread", 2)(rows.T, guess)
    np.testing.assert_allclose(m.to_numpy(values).T, batch.performance, rtol=1e-9)
    assert m.to_numpy(residual).max() < 1e-6  # |dF/day| at the maximum [N per m/s²]


def test_ad_through_the_nested_rootfinder_equals_local_sensitivities(spp, engine, problem, hp):
    h = m.msym("h", 24)
    jac = m.Function("j", [h], [m.jacobian(spp(h, 7.0)[0], h)])
    ad = m.to_numpy(jac(hp)) * 1e-3  # per mm
    base = evaluate(problem)
    formula = local_sensitivities(engine, problem, None, base.performance["ay_at_max_mps2"])
    np.testing.assert_allclose(ad, formula.loc[list(PERFORMANCE), list(ALL_OFFSETS)].to_numpy(),
                               rtol=1e-6, atol=1e-9)  # fmt: skip
