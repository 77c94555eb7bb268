"""The figures of the analysis of a sweep (thesis Figures 5.4, 5.5, 6.1-6.4 and the sensitivities).

Each takes the tables it draws and the path of its PNG, and returns that path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from suspopt.figures.curves import new_figure, save, save_atomic


def pearson_matrix(pearson: pd.DataFrame, path: Path) -> Path:
    """The Pearson matrix as a heatmap with its values (thesis Table 5.4)."""
    fig, ax = new_figure(figsize=(8, 6.6))
    im = ax.imshow(pearson.to_numpy(), vmin=-1, vmax=1, cmap="RdBu_r")
    names = list(pearson.columns)
    ax.set_xticks(range(len(names)), names, rotation=70, ha="right", fontsize=7)
    ax.set_yticks(range(len(names)), names, fontsize=7)
    for i in range(len(names)):
        for j in range(len(names)):
            ax.text(j, i, f"{pearson.iat[i, j]:.2f}", ha="center", va="center", fontsize=5.5)
    fig.colorbar(im, ax=ax, shrink=0.8)
    ax.set_title("Pearson matrix of design factors and performance (thesis Table 5.4)", fontsize=9)
    return save(fig, path, tight=True)


def castor_trail_scatter(data: pd.DataFrame, factors, response: str, path: Path) -> Path:
    """``response`` against each of ``factors`` (castor, castor trail), side by side (Figures 5.4, 6.1)."""
    fig, axes = new_figure(1, len(factors), figsize=(5 * len(factors), 4), squeeze=False)
    for ax, f in zip(axes[0], factors, strict=True):
        ax.scatter(data[f], data[response], s=8, alpha=0.6)
        ax.set_xlabel(f)
        ax.set_ylabel(response)
        ax.grid(alpha=0.4)
    fig.suptitle("Castor and castor trail against the first response (thesis Figures 5.4, 6.1)")
    return save(fig, path, tight=True)


def kingpin_offsets(data: pd.DataFrame, path: Path) -> Path:
    """Kingpin offset at the wheel centre against that at the ground (Figure 6.4)."""
    fig, ax = new_figure(figsize=(5.5, 4.2))
    ax.scatter(data["kingpin_offset_wc_mm"], data["scrub_radius_mm"], s=8, alpha=0.6)
    ax.set_xlabel("kingpin_offset_wc_mm")
    ax.set_ylabel("scrub_radius_mm (kingpin offset at ground)")
    ax.set_title("Kingpin offsets at the wheel centre and at the ground (Figure 6.4)", fontsize=9)
    ax.grid(alpha=0.4)
    return save(fig, path, tight=True)


def castor_trail_model(
    data: pd.DataFrame, response: str, prediction: pd.Series, factors, surface: dict | None, path: Path
) -> Path:
    """The model on castor and castor trail: predicted against simulated, and with both factors its
    response surface (``surface``: grids "castor_deg", "castor_trail_mm", "value") (Figures 6.2, 6.3)."""
    observed = data[response]
    fig, axes = new_figure(1, 2 if surface else 1, figsize=(11 if surface else 5.5, 4.4), squeeze=False)
    axes = axes[0]
    axes[0].scatter(prediction, observed, s=8, alpha=0.6)
    lim = [min(prediction.min(), observed.min()), max(prediction.max(), observed.max())]
    axes[0].plot(lim, lim, "k--", lw=1)
    axes[0].set_xlabel(f"predicted {response} ({', '.join(factors)})")
    axes[0].set_ylabel(f"simulated {response}")
    axes[0].grid(alpha=0.4)
    if surface:
        cs = axes[1].contourf(surface["castor_deg"], surface["castor_trail_mm"], surface["value"],
                              levels=15, cmap="viridis")  # fmt: skip
        axes[1].scatter(data["castor_deg"], data["castor_trail_mm"], c="w", s=4, alpha=0.5)
        fig.colorbar(cs, ax=axes[1], label=response)
        axes[1].set_xlabel("castor_deg")
        axes[1].set_ylabel("castor_trail_mm")
    fig.suptitle("Model on castor and castor trail alone (thesis Figures 6.2, 6.3)")
    return save(fig, path, tight=True)


def castor_levels(
    data: pd.DataFrame, response: str, levels, labels: pd.Series, prediction: pd.Series, path: Path
) -> Path:
    """Predicted against simulated ``response``, one colour per castor level of ``levels`` (``labels``:
    each row's level; ``prediction``: from its level's model) (Figure 5.5)."""
    fig, ax = new_figure(figsize=(6, 4.4))
    for lv in levels:
        rows = labels == lv
        castor = data.loc[rows, "castor_deg"]
        ax.scatter(prediction[rows], data.loc[rows, response], s=8, alpha=0.6,
                   label=f"{castor.min():.2f}–{castor.max():.2f}° (n = {int(rows.sum())})")  # fmt: skip
    ax.set_xlabel(f"predicted {response} (all design factors, per level)")
    ax.set_ylabel(f"simulated {response}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.4)
    ax.set_title("Models split by castor level (thesis Figure 5.5)", fontsize=9)
    return save(fig, path, tight=True)


def partial_dependence(
    pd_table: pd.DataFrame, data: pd.DataFrame, response: str, unit: str, path: Path
) -> Path:
    """One panel per factor of ``pd_table`` (factor, value, prediction): the partial dependence of
    ``response`` on it, with the rows of ``data`` as a rug along the axis."""
    factors = list(dict.fromkeys(pd_table["factor"]))
    cols = min(3, len(factors))
    rows = -(-len(factors) // cols)
    fig, axes = new_figure(rows, cols, figsize=(3.6 * cols, 2.9 * rows), sharey=True, squeeze=False)
    for ax, f in zip(axes.ravel(), factors, strict=False):
        d = pd_table[pd_table["factor"] == f]
        ax.plot(d["value"], d["prediction"], lw=1.6)
        ax.plot(data[f], np.zeros(len(data)), "|", color="k", alpha=0.3, ms=8,
                transform=ax.get_xaxis_transform())  # fmt: skip
        ax.set_xlabel(f, fontsize=8)
        ax.grid(alpha=0.4)
    for ax in axes[:, 0]:
        ax.set_ylabel(f"{response} [{unit}]" if unit else response, fontsize=8)
    for ax in axes.ravel()[len(factors):]:
        ax.set_visible(False)
    fig.suptitle(f"Partial dependence of {response} on each design factor (recommended model)", fontsize=9)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.24 / rows, top=1 - 0.12 / rows, wspace=0.08,
                        hspace=0.45)  # fixed margins: a tight layout would draw it twice  # fmt: skip
    return save_atomic(fig, path)


def local_sensitivity(local: pd.DataFrame, rows, path: Path) -> Path:
    """Bars of the local sensitivities of the performance parameters ``rows`` to each coordinate."""
    fig, axes = new_figure(len(rows), 1, figsize=(11, 3.25 * len(rows)), squeeze=False)
    for ax, r in zip(axes[:, 0], rows, strict=True):
        v = local.loc[r]
        ax.bar(range(len(v)), v.to_numpy(), color=["tab:red" if x < 0 else "tab:blue" for x in v])
        ax.set_xticks(range(len(v)), [c.replace("_mm", "") for c in v.index], rotation=60, fontsize=7)
        ax.set_ylabel(f"d {r} / d mm", fontsize=8)
        ax.grid(alpha=0.4, axis="y")
    fig.suptitle("Exact local sensitivities at the base design (AD through the rootfinders)")
    return save(fig, path, tight=True)


def sobol_indices(sobol: pd.DataFrame, path: Path) -> Path:
    """First-order and total Sobol indices per offset: one panel per response (two columns), the
    factors sorted by their total index, largest on top, with the 95 % intervals as error bars when
    ``sobol`` has ``S1_conf`` and ``ST_conf``. When any first-order estimate is below 0, the title
    says that such an estimate is the estimator's noise."""
    resps = list(dict.fromkeys(sobol["response"]))
    cols = min(2, len(resps))
    rows = -(-len(resps) // cols)
    panel_h = 1.0 + 0.32 * sobol["factor"].nunique()
    fig, axes = new_figure(rows, cols, figsize=(4.6 * cols, panel_h * rows + 0.8), squeeze=False)
    conf = {"S1_conf", "ST_conf"} <= set(sobol.columns)
    for k, ax in enumerate(axes.flat):
        if k >= len(resps):
            ax.set_axis_off()
            continue
        d = sobol[sobol["response"] == resps[k]].sort_values("ST", kind="stable")
        ys = np.arange(len(d))
        for col, shift, label, colour in (("ST", 0.2, "total", "C1"), ("S1", -0.2, "first order", "C0")):
            ax.barh(ys + shift, d[col], 0.38, xerr=d[f"{col}_conf"] if conf else None, label=label,
                    color=colour, capsize=2, error_kw={"lw": 0.8})  # fmt: skip
        ax.axvline(0, color="k", lw=0.8)
        ax.set_yticks(ys, [f.replace("_mm", "") for f in d["factor"]], fontsize=8)
        ax.tick_params(axis="x", labelsize=8)
        ax.set_title(resps[k], fontsize=9)
        ax.grid(alpha=0.4, axis="x")
    axes.flat[0].legend(fontsize=8, loc="lower right")
    title = "Global (Sobol) sensitivity to the hardpoint offsets over the sweep's range"
    if conf:
        title += ", with 95 % bootstrap intervals"
    if (sobol["S1"] < 0).any():
        title += "\nA first-order estimate below 0 is the estimator's noise: an index is ≥ 0 by definition."
    fig.suptitle(title, fontsize=10)
    return save(fig, path, tight=True)
