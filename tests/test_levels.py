"""Castor levels from gaps in the data, and the partial dependence that replaces them."""

import numpy as np
import pandas as pd
import pytest

from suspopt.statistics.levels import level_table, levels, partial_dependence


def test_separated_clusters_of_uneven_size_are_found_exactly():
    rng = np.random.default_rng(0)
    centres, halfwidths, counts = (1.0, 2.0, 3.5), (0.05, 0.1, 0.02), (40, 150, 15)
    truth = np.repeat([0, 1, 2], counts)
    spread = zip(centres, halfwidths, counts, strict=True)
    values = np.concatenate([c + rng.uniform(-w, w, k) for c, w, k in spread])
    order = rng.permutation(len(values))
    s = pd.Series(values[order], index=np.arange(len(values)) + 100)
    labels = levels(s)
    assert labels is not None
    np.testing.assert_array_equal(labels.to_numpy(), truth[order])
    assert list(level_table(s, labels)["n"]) == list(counts)


def test_a_few_distinct_values_are_each_a_level():
    s = pd.Series(np.repeat([2.0, 3.0, 4.5], [30, 60, 30]))
    labels = levels(s)
    assert labels is not None and list(labels.value_counts().sort_index()) == [30, 60, 30]


@pytest.mark.parametrize("n", [20, 100, 512, 2000])
def test_uniform_values_form_no_levels(n):
    rng = np.random.default_rng(n)
    for _ in range(10):
        assert levels(pd.Series(rng.uniform(2, 4, n))) is None
        assert levels(pd.Series(rng.normal(3, 0.5, n))) is None


def test_a_small_cluster_is_not_a_level():
    # 5 of 200 values far from the rest: under MIN_SHARE, so no split at all
    s = pd.Series(np.r_[np.linspace(0, 1, 195), np.linspace(10, 10.1, 5)])
    assert levels(s) is None


def test_partial_dependence_of_an_additive_model_is_its_one_factor_function():
    rng = np.random.default_rng(1)
    data = pd.DataFrame({"u": rng.uniform(-1, 2, 80), "v": rng.normal(size=80), "w": rng.uniform(0, 3, 80)})
    parts = {"u": lambda x: np.sin(3 * x), "v": lambda x: x**3 - x, "w": lambda x: np.exp(-x)}

    def predict(d):
        return sum(f(d[c].to_numpy()) for c, f in parts.items())

    pd_table = partial_dependence(predict, data, list(parts), points=25)
    for c, f in parts.items():
        d = pd_table[pd_table["factor"] == c]
        assert len(d) == 25 and d["value"].min() == data[c].min() and d["value"].max() == data[c].max()
        offset = d["prediction"].to_numpy() - f(d["value"].to_numpy())
        others = sum(g(data[k].to_numpy()).mean() for k, g in parts.items() if k != c)
        np.testing.assert_allclose(offset, others, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_thesis512_castor_levels_follow_the_design():
    """thesis512 is 2^8 in each of two phases (offsets at -r or 0, then 0 or +r). Castor is the tilt of
    the axis from the lower ball joint h3 up to the strut top h4, set by h4_dx - h3_dx in {-r, 0, +r}
    (x points rearward: a strut top further back is more castor). Per phase the (h3_dx, h4_dx) pairs
    have 64 rows each, two of them with difference 0: levels of 64 + 64, 128 + 128 and 64 + 64 rows.
    The vertical offsets only spread each level a little."""
    import suspopt

    problem = suspopt.load_problem("problems/thesis_mcpherson.toml")
    df = suspopt.sweep(problem, "thesis512", convention="thesis")
    labels = levels(df["castor_deg"])
    assert labels is not None
    diff = (df["h4_dx_mm"] - df["h3_dx_mm"]).to_numpy()
    r = np.abs(diff).max()
    np.testing.assert_array_equal(labels.to_numpy(), np.searchsorted([-r, 0, r], diff))
    t = level_table(df["castor_deg"], labels)
    assert list(t["n"]) == [128, 256, 128] and t["n"].sum() == 512
    assert (t["max"].to_numpy()[:-1] < t["min"].to_numpy()[1:]).all()  # ranges do not overlap
