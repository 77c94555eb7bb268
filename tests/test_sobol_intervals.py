"""The bootstrap confidence intervals of the Sobol indices (suspopt.studies.sensitivity)."""

import numpy as np
import pandas as pd

from suspopt.studies.sensitivity import global_indices, sobol_indices

WEIGHTS = np.array([1.0, 2.0, 3.0])
# y = sum a_i x_i, x_i independent and uniform: Var(y) = sum a_i² Var(x), and x_i alone explains
# a_i² Var(x) of it with no interaction, so S1_i = ST_i = a_i² / sum a_j²
LINEAR = WEIGHTS**2 / (WEIGHTS**2).sum()
# Ishigami, a = 7, b = 0.1 on [-pi, pi]^3 (Saltelli et al., Global Sensitivity Analysis: The Primer)
ISHIGAMI_S1 = np.array([0.3139, 0.4424, 0.0])
ISHIGAMI_ST = np.array([0.5576, 0.4424, 0.2437])


def linear(df):
    return pd.DataFrame({"y": df.to_numpy() @ WEIGHTS})


def test_linear_model_estimates_lie_within_their_intervals_which_shrink_as_one_over_root_n():
    names, ranges = ["x1", "x2", "x3"], [(0.0, 1.0)] * 3
    small = global_indices(linear, names, ranges, n=512, seed=2)
    large = global_indices(linear, names, ranges, n=2048, seed=2)
    for idx in (small, large):
        for col in ("S1", "ST"):
            conf = idx[f"{col}_conf"].to_numpy()
            assert (conf > 0).all()
            assert (np.abs(idx[col].to_numpy() - LINEAR) <= 3 * conf).all(), (col, idx)
    # four times the rows: half the width (bootstrap noise on each ratio, so the mean of six)
    ratio = np.mean([small[c] / large[c] for c in ("S1_conf", "ST_conf")])
    assert 1.6 < ratio < 2.5, ratio


def ishigami(x):
    return np.sin(x[:, 0]) + 7 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])


def test_the_95_percent_intervals_cover_the_true_ishigami_indices_about_95_percent_of_the_time():
    # independent random rows (the bootstrap's own assumption), 20 studies of 256 rows
    hits, total, estimates, widths = 0, 0, [], []
    for r in range(20):
        rng = np.random.default_rng(100 + r)
        a, b = rng.uniform(-np.pi, np.pi, (2, 256, 3))
        fab = []
        for i in range(3):
            x = a.copy()
            x[:, i] = b[:, i]
            fab.append(ishigami(x))
        d = sobol_indices(ishigami(a), ishigami(b), fab, seed=r)
        hits += (np.abs(d["S1"] - ISHIGAMI_S1) <= d["S1_conf"]).sum()
        hits += (np.abs(d["ST"] - ISHIGAMI_ST) <= d["ST_conf"]).sum()
        total += 6
        estimates.append(d[["S1", "ST"]].to_numpy())
        widths.append(d[["S1_conf", "ST_conf"]].to_numpy())
    # 120 intervals at 95 %: the binomial sd is 2 %, so 85 % is five sd below; a bootstrap that
    # ignored the resampling or scaled the width wrong would fall far outside 85..100 %
    assert 0.85 <= hits / total, hits / total
    # and not wider than it needs to be: the half-width against 1.96 sd of the estimates over the
    # studies (an sd of 20 values is good to about 16 %, so the mean over the six indices)
    ratio = np.mean(np.mean(widths, axis=0) / (1.96 * np.std(estimates, axis=0, ddof=1)))
    assert 0.75 < ratio < 1.35, ratio


def test_the_point_estimates_do_not_depend_on_the_bootstrap():
    rng = np.random.default_rng(0)
    fa, fb = rng.normal(size=300), rng.normal(size=300)
    fab = [fa + 0.5 * rng.normal(size=300) for _ in range(3)]
    one = sobol_indices(fa, fb, fab)
    other = sobol_indices(fa, fb, fab, resamples=20, seed=7)
    assert one[["S1", "ST"]].equals(other[["S1", "ST"]])
    assert not one["S1_conf"].equals(other["S1_conf"])


def test_the_figure_reads_at_report_width_with_and_without_intervals(tmp_path):
    from matplotlib.image import imread

    from suspopt.figures.analysis import sobol_indices as figure

    rows = [{"response": r, "factor": f"offset_{i}_mm", "S1": 0.1 * i - 0.05, "ST": 0.1 * i + 0.02,
             "S1_conf": 0.03, "ST_conf": 0.02} for r in ("a", "b", "c") for i in range(6)]  # fmt: skip
    sobol = pd.DataFrame(rows)
    with_ci = imread(figure(sobol, tmp_path / "ci.png"))
    without = imread(figure(sobol.drop(columns=["S1_conf", "ST_conf"]), tmp_path / "plain.png"))
    # three responses in two columns of about 4.6 in: some 1000 px wide at the figures' dpi, taller
    # than one row of panels
    for image in (with_ci, without):
        height, width = image.shape[:2]
        assert 900 <= width <= 1200 and height > 0.6 * width
