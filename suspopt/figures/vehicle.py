"""Figures of the whole car in a steady turn (``[load_case] type = "vehicle"``), from its curve.

The curve is a DataFrame with one row per ay: ``ay_mps2``, ``sw_angle_deg``, ``rack_force_N``,
``roll_deg`` and ``fl_fz_N`` .. ``rr_fz_N`` (the OUT columns of :mod:`suspopt.model.vehicle`), and
optionally ``converged`` (rows where it is False are left out).
"""

from __future__ import annotations

from pathlib import Path

from suspopt.figures.curves import TITLE, new_figure, save

WHEELS = (("fl", "front left"), ("fr", "front right"), ("rl", "rear left"), ("rr", "rear right"))
AY_LABEL = "lateral acceleration ay [m/s²]"
VEHICLE_FIGURE_FILES = ("vehicle_steering.png", "vehicle_loads.png")


def _kept(curve):
    return curve[curve["converged"].to_numpy(bool)] if "converged" in curve else curve


def steering_figure(curve, out_dir, *, maximum=None, title="") -> Path:
    """Steering-wheel angle and rack force against ay, two panels; ``maximum`` = (ay, force) of
    the largest rack force, marked."""
    c = _kept(curve)
    fig, (top, bottom) = new_figure(2, 1, figsize=(6.4, 6.4), sharex=True)
    ay = c["ay_mps2"].to_numpy(float)
    top.plot(ay, c["sw_angle_deg"].to_numpy(float), ".-", lw=1.4)
    top.set_ylabel("steering-wheel angle [deg]")
    top.set_title(title or "Whole car, steady left turn", **TITLE)
    bottom.plot(ay, c["rack_force_N"].to_numpy(float), ".-", lw=1.4, color="tab:red")
    if maximum is not None:
        bottom.plot(*maximum, "kx", ms=9, label=f"max {maximum[1]:.0f} N at {maximum[0]:.3f} m/s²")
        bottom.legend(fontsize=8, loc="lower center")
    bottom.set_ylabel("net rack force [N] (+ centring)")
    bottom.set_xlabel(AY_LABEL)
    for ax in (top, bottom):
        ax.grid(True, alpha=0.4)
    return save(fig, Path(out_dir) / VEHICLE_FIGURE_FILES[0], tight=True)


def loads_figure(curve, out_dir, *, title="") -> Path:
    """The four wheels' vertical loads against ay, and the body's roll angle below them."""
    c = _kept(curve)
    fig, (top, bottom) = new_figure(2, 1, figsize=(6.4, 6.4), sharex=True, height_ratios=(2, 1))
    ay = c["ay_mps2"].to_numpy(float)
    for w, name in WHEELS:
        top.plot(ay, c[f"{w}_fz_N"].to_numpy(float), ".-", lw=1.4, label=name)
    top.set_ylabel("vertical load Fz [N]")
    top.set_ylim(bottom=min(0.0, top.get_ylim()[0]))  # loads from zero: lift-off is at the axis
    top.legend(fontsize=8)
    top.set_title(title or "Whole car, steady left turn", **TITLE)
    bottom.plot(ay, c["roll_deg"].to_numpy(float), ".-", lw=1.4, color="tab:gray")
    bottom.set_ylabel("roll [deg]")
    bottom.set_xlabel(AY_LABEL)
    for ax in (top, bottom):
        ax.grid(True, alpha=0.4)
    return save(fig, Path(out_dir) / VEHICLE_FIGURE_FILES[1], tight=True)


def vehicle_figures(curve, out_dir, *, maximum=None, title="") -> list[Path]:
    """Both figures of a whole-car curve (:data:`VEHICLE_FIGURE_FILES`); returns their paths."""
    return [
        steering_figure(curve, out_dir, maximum=maximum, title=title),
        loads_figure(curve, out_dir, title=title),
    ]
