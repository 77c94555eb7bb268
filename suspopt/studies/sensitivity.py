"""Sensitivities of the steering performance to the hardpoints: local (exact, AD) and global.

Local: d SPP / d (hardpoint coordinate) at a design, through the rootfinders. For the maximum,
the envelope theorem gives dF*/dp = dF/dp at ay* (dF/day = 0 there), and the implicit function
theorem on dF/day = 0 gives d ay*/dp = -(d²F/day dp) / (d²F/day²).

Global: first-order and total Sobol indices by the Saltelli (2010) first-order and Jansen (1999)
total estimators on A, B and the column-swapped matrices A_B^(i), from scrambled Sobol points, with
bootstrap confidence intervals.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from suspopt.core import maths as m
from suspopt.model.performance import PERFORMANCE, max_condition_values, rate_expressions

# ----------------------------------------------------------------------------------------------
# global


def saltelli_matrices(d: int, n: int, seed: int = 0):
    """Base matrices A, B (n, d) in the unit cube and the list of A_B^(i)."""
    from scipy.stats import qmc

    unit = qmc.Sobol(d=2 * d, scramble=True, seed=np.random.default_rng(seed)).random(n)
    a, b = unit[:, :d], unit[:, d:]
    ab = []
    for i in range(d):
        x = a.copy()
        x[:, i] = b[:, i]
        ab.append(x)
    return a, b, ab


BOOTSTRAP = 200  # bootstrap replicates for the confidence intervals of the Sobol indices


def sobol_indices(fa: np.ndarray, fb: np.ndarray, fab: list, resamples: int = BOOTSTRAP, seed: int = 0):
    """First (S1) and total (ST) indices from model values on A, B and each A_B^(i), with their 95 %
    confidence intervals.

    ``S1_conf`` and ``ST_conf`` are half-widths, as SALib's ``*_conf``: half the distance between the
    2.5 and 97.5 percentiles of the index over ``resamples`` bootstrap replicates, each of which
    draws the n base rows (the same rows of A, B and every A_B^(i)) with replacement (seeded by
    ``seed``). An index is >= 0 by definition; an estimate below 0 is the estimator's noise.
    """
    var = np.var(np.concatenate([fa, fb]), ddof=1)
    s1 = [float(np.mean(fb * (f - fa)) / var) for f in fab]
    st = [float(0.5 * np.mean((fa - f) ** 2) / var) for f in fab]
    rows = np.random.default_rng(seed).integers(0, len(fa), size=(resamples, len(fa)))
    a, b = fa[rows], fb[rows]
    var_b = np.var(np.concatenate([a, b], axis=1), ddof=1, axis=1)

    def half_width(estimates):
        lo, hi = np.percentile(estimates, [2.5, 97.5])
        return float(hi - lo) / 2

    s1_conf = [half_width(np.mean(b * (f[rows] - a), axis=1) / var_b) for f in fab]
    st_conf = [half_width(0.5 * np.mean((a - f[rows]) ** 2, axis=1) / var_b) for f in fab]
    return pd.DataFrame({"S1": s1, "S1_conf": s1_conf, "ST": st, "ST_conf": st_conf})


def global_indices(evaluate_rows, names, ranges_mm, n: int = 512, seed: int = 0):
    """Sobol indices of every column of ``evaluate_rows(offsets DataFrame) -> DataFrame``.

    ``ranges_mm`` gives (low, high) per factor. Rows where the model failed (NaN) are dropped from
    all matrices together. Returns a long DataFrame: response, factor, S1, S1_conf, ST, ST_conf,
    samples (the ``*_conf`` are the half-widths of bootstrap 95 % intervals, see :func:`sobol_indices`).
    """
    d = len(names)
    a, b, ab = saltelli_matrices(d, n, seed)
    lo = np.array([r[0] for r in ranges_mm])
    hi = np.array([r[1] for r in ranges_mm])
    blocks = [a, b, *ab]
    offsets = pd.DataFrame(np.vstack([lo + u * (hi - lo) for u in blocks]), columns=list(names))
    values = evaluate_rows(offsets)
    out = []
    for response in values.columns:
        v = values[response].to_numpy(float).reshape(len(blocks), n)
        good = np.isfinite(v).all(axis=0)
        idx = sobol_indices(v[0, good], v[1, good], [v[2 + i, good] for i in range(d)], seed=seed)
        idx.insert(0, "factor", list(names))
        idx.insert(0, "response", response)
        idx["samples"] = int(good.sum())
        out.append(idx)
    return pd.concat(out, ignore_index=True)


# ----------------------------------------------------------------------------------------------
# local


def local_sensitivities(engine, problem, offsets=None, ay_star: float | None = None) -> pd.DataFrame:
    """Exact d SPP / d hardpoint coordinate [unit per mm] at a design; rows SPPs, columns offsets
    (and, with bushings, d SPP / d rate [unit per % of the rate], columns the rate names).

    ``ay_star`` is the ay of the maximum at this design (from :func:`~suspopt.model.evaluate.evaluate`).
    """
    hp_val = problem.design_vector(offsets)
    hp, ay = m.msym("hp", engine.graph.n_hp), m.msym("ay")
    out = max_condition_values(engine, hp, ay, float(engine.slip.start(ay_star)))
    force, slip, f_a = out["rack_force_N"], out["slip_deg"], out["slope_N_per_mps2"]
    f_aa = m.jacobian(f_a, ay)
    f_ap = m.jacobian(f_a, hp)
    f_p = m.jacobian(force, hp)
    dalpha = m.jacobian(slip, ay)
    d_ay = -f_ap / f_aa
    rows = {
        "max_rack_force_N": f_p,  # envelope theorem
        "ay_at_max_mps2": d_ay,
        "slip_at_max_deg": m.jacobian(slip, hp) + dalpha * d_ay,  # direct: the camber of a .tir tyre
    }
    for name, rate in rate_expressions(engine, hp).items():
        rows[name] = m.jacobian(rate, hp)
    fn = m.Function("local_sens", [hp, ay], [m.vertcat(*[rows[k] for k in PERFORMANCE])])
    # per m -> per mm, per coordinate -> per offset (an offset moves its point's followers too);
    # a bushing rate's factor -> per % of its rate
    values = problem.per_variable(m.to_numpy(fn(hp_val, ay_star)))
    return pd.DataFrame(values, index=list(PERFORMANCE), columns=list(problem.variable_names()))
