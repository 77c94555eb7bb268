"""The tornado chart of a tolerance analysis, drawn from arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from suspopt.figures.curves import new_figure, save_atomic


def tornado_figure(path, names, shares, change, *, quantity: str, nominal: float, sigma: float,
                   left_out: int = 0, left_out_share: float = 0.0) -> Path:  # fmt: skip
    """Bars of the first-order change of ``quantity`` when each coordinate moves by +-1 sigma.

    ``names``, ``shares`` (of the variance) and ``change`` (at +1 sigma) per coordinate, the
    first on top; ``left_out`` coordinates not drawn hold ``left_out_share`` of the variance
    (said in the title when it is not 0). Written atomically to ``path``.
    """
    fig, ax = new_figure(figsize=(6.8, 0.3 * max(len(names), 1) + 1.5))
    y = np.arange(len(names))[::-1]
    plus = np.asarray(change, dtype=float)
    ax.barh(y, plus, color="tab:red", label="coordinate +1 sigma")
    ax.barh(y, -plus, color="tab:blue", label="coordinate -1 sigma")
    ax.set_yticks(y, [f"{k} ({100 * v:.1f} %)" for k, v in zip(names, shares, strict=True)], fontsize=8)
    ax.axvline(0.0, color="k", lw=0.7)
    unit = "N" if quantity.endswith("_N") else ""
    ax.set_xlabel(f"first-order change of {quantity} [{unit or 'unit'}]")
    title = f"{quantity} = {nominal:.5g} {unit}, first-order sigma {sigma:.4g} {unit}"
    if left_out_share > 0:
        title += f"\n{left_out} further coordinates: {100 * left_out_share:.1f} % of the variance"
    ax.set_title(title, fontsize=9)
    ax.grid(True, axis="x", alpha=0.4)
    ax.legend(fontsize=7, loc="lower right")
    fig.subplots_adjust(
        left=0.36, right=0.97, bottom=0.75 / fig.get_figheight(), top=1 - 0.55 / fig.get_figheight()
    )
    return save_atomic(fig, path)
