"""The figure of a Pareto front over a cloud of random designs, drawn from arrays."""

from __future__ import annotations

from pathlib import Path

from suspopt.figures.curves import new_figure, save_atomic


def pareto_figure(path, front_x, front_y, *, xlabel: str, ylabel: str, title: str, cloud=None) -> Path:
    """The front (``front_x``, ``front_y``) as a line of points over the random designs.

    ``cloud``: None, or ``(x, y, feasible)`` of the converged random designs (``feasible`` a
    boolean array: grey if a design meets the constraints, light grey if not). Written
    atomically to ``path``.
    """
    fig, ax = new_figure(figsize=(6.6, 4.8))
    if cloud is not None:
        x, y, feas = cloud
        ax.scatter(x[~feas], y[~feas], s=5, color="0.85", label="random designs violating a constraint")
        ax.scatter(x[feas], y[feas], s=5, color="0.55", label="random designs")
    ax.plot(front_x, front_y, "o-", color="tab:red", ms=5, lw=1.4, label="Pareto front (IPOPT)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize=7)
    fig.subplots_adjust(left=0.15, right=0.97, bottom=0.12, top=0.92)
    return save_atomic(fig, path)
