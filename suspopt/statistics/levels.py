"""Castor levels read from the data, and the partial dependence that replaces them on a continuous design.

The rule (:func:`levels`): sort the values and take the m largest gaps between neighbours as the
boundaries, for m = 1, 2, ... up to ``max_levels - 1``; the first m whose every boundary gap is at
least :data:`GAP_TO_WIDTH` (2) times the width (max - min) of each of the two groups it separates,
and whose every group holds at least :data:`MIN_SHARE` (5 %) of the values, gives the levels.
When no m does, there are no levels: the values are continuous (an LHS), or too unevenly spread
for groups to stand out.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

GAP_TO_WIDTH = 2.0  # a boundary gap is at least this many times the width of either group beside it
MIN_SHARE = 0.05  # every level holds at least this fraction of the values
MAX_LEVELS = 6
PD_POINTS = 40  # grid of a partial dependence, per factor


def levels(values: pd.Series, max_levels: int = MAX_LEVELS) -> pd.Series | None:
    """Level of each value (0 = lowest), or None when the values do not form levels (see the
    module docstring)."""
    v = np.sort(values.to_numpy(float))
    n = len(v)
    gaps = np.diff(v)
    order = np.argsort(-gaps, kind="stable")
    for m in range(1, max_levels):
        cut = np.sort(order[:m])
        if gaps[cut].min() <= 0:
            return None  # fewer than m + 1 distinct values
        starts, ends = np.r_[0, cut + 1], np.r_[cut, n - 1]  # index ranges of the groups
        width = v[ends] - v[starts]
        share = (ends - starts + 1) / n
        separated = all(gaps[c] >= GAP_TO_WIDTH * max(width[i], width[i + 1]) for i, c in enumerate(cut))
        if separated and share.min() >= MIN_SHARE:
            edges = [-np.inf, *((v[c] + v[c + 1]) / 2 for c in cut), np.inf]
            return pd.Series(pd.cut(values, edges, labels=False), index=values.index, name="level")
    return None


def level_table(values: pd.Series, labels: pd.Series) -> pd.DataFrame:
    """Per level its range and count: level, min, max, n."""
    g = values.groupby(labels)
    return pd.DataFrame({"level": g.min().index.astype(int), "min": g.min().to_numpy(),
                         "max": g.max().to_numpy(), "n": g.size().to_numpy()})  # fmt: skip


def partial_dependence(predict, data: pd.DataFrame, factors, points: int = PD_POINTS) -> pd.DataFrame:
    """The partial dependence of ``predict`` (rows -> values) on each factor: the mean prediction
    over the rows of ``data`` with that factor set to each of ``points`` values over its range.
    Columns: factor, value, prediction."""
    rows = []
    for f in factors:
        grid = np.linspace(data[f].min(), data[f].max(), points)
        for x in grid:
            mean = float(np.mean(predict(data.assign(**{f: x}))))
            rows.append({"factor": f, "value": float(x), "prediction": mean})
    return pd.DataFrame(rows)
