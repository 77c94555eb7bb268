"""The figure of the study across suspension types: out-of-type prediction against simulation."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from suspopt.figures.curves import new_figure, save


def out_of_type_prediction(
    observed: pd.Series, predictions: dict, names: dict, degree: int, path: Path
) -> Path:
    """One panel per direction (row) and factor set (column): the predictions of a model fitted on one
    type against the simulated ``observed`` values of the other's rows.

    ``observed``: the response's simulated values over every type's rows, named after it;
    ``predictions``: (fitted on, predicts, factor set) -> predicted Series (indexed as ``observed``);
    ``names``: label -> the type's name on the axes.
    """
    resp = observed.name
    sets = list(dict.fromkeys(k[2] for k in predictions))
    pairs = list(dict.fromkeys((k[0], k[1]) for k in predictions))
    fig, axes = new_figure(len(pairs), len(sets), figsize=(4.2 * len(sets), 3.8 * len(pairs)), squeeze=False)
    for i, (src, dst) in enumerate(pairs):
        for j, fs in enumerate(sets):
            ax = axes[i][j]
            pred = predictions[(src, dst, fs)]
            y = observed.loc[pred.index]
            ax.scatter(y, pred, s=6, alpha=0.5)
            lim = [min(y.min(), pred.min()), max(y.max(), pred.max())]
            ax.plot(lim, lim, "k--", lw=1)
            ax.set_xlabel(f"simulated {resp}, {names[dst]}", fontsize=8)
            ax.set_ylabel(f"predicted, fitted on {names[src]}", fontsize=8)
            ax.set_title(fs, fontsize=8)
            ax.grid(alpha=0.4)
    fig.suptitle(f"Out-of-type prediction of {resp} (degree {degree})")
    return save(fig, path, tight=True)
