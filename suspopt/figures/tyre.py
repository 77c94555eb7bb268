"""The figure of a tyre file's curves: Fy and Mz against slip angle, one line per load and camber."""

from __future__ import annotations

from pathlib import Path

from suspopt.figures.curves import new_figure, save_atomic


def tyre_curves(table, path, *, title: str) -> Path:
    """Draw the table of :func:`suspopt.tyres.mf61.curve_table` to the PNG ``path``, written whole
    or not at all (through a temporary file beside it)."""
    fig, (ax_fy, ax_mz) = new_figure(2, 1, figsize=(7.0, 7.2), sharex=True)
    for (f, g), part in table.groupby(["fz_N", "camber_deg"], sort=False):
        label = f"Fz {f:g} N, camber {g:g} deg"
        ax_fy.plot(part["slip_deg"], part["fy_N"], lw=1.3, label=label)
        ax_mz.plot(part["slip_deg"], part["mz_Nm"], lw=1.3, label=label)
    ax_fy.set_ylabel("lateral force Fy [N]")
    ax_mz.set_ylabel("aligning moment Mz [N·m]")
    ax_mz.set_xlabel("slip angle [deg]")
    for ax in (ax_fy, ax_mz):
        ax.grid(True, alpha=0.4)
        ax.axhline(0.0, color="k", lw=0.6)
    ax_fy.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.08, top=0.94, hspace=0.08)
    return save_atomic(fig, path)
