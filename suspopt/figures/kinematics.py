"""Figures of the kinematic sweeps (:mod:`suspopt.model.kinematic_sweeps`): one PNG per table.

Drawn with the helpers of :mod:`suspopt.figures.curves` (a Figure on its own Agg canvas, no pyplot,
matplotlib imported with the first figure, fast PNG encoding).
"""

from __future__ import annotations

from pathlib import Path

from suspopt.figures import curves as plots

BUMP_PANELS = (
    ("camber_deg", "camber [deg]"), ("toe_deg", "toe [deg] (+ in)"),
    ("castor_deg", "castor [deg]"), ("kpi_deg", "KPI [deg]"),
    ("mechanical_trail_mm", "mechanical trail [mm]"), ("scrub_radius_mm", "kingpin offset at ground [mm]"),
    ("kingpin_offset_wc_mm", "kingpin offset at WC [mm]"), ("castor_offset_wc_mm", "hub trail [mm]"),
    ("half_track_change_mm", "half-track change [mm]"), ("roll_centre_height_mm", "roll-centre height [mm]"),
    ("damper_ratio", "damper ratio [-]"), ("wheel_travel_mm", "wheel-centre travel [mm]"),
)  # fmt: skip


def _grid(rows: int, cols: int, size):
    fig, axes = plots.new_figure(rows, cols, figsize=size, squeeze=False)
    return fig, axes.ravel()


def _save_titled(fig, path: Path, title: str) -> Path:
    fig.suptitle(title)
    return plots.save(fig, path, tight=True)


def bump_figure(df, out_dir, title="") -> Path:
    """The bump table: each quantity against bump travel (vertical axis, as Lotus draws it)."""
    fig, axes = _grid(3, 4, (16, 9.6))
    ok = df[df["converged"]]
    for ax, (col, label) in zip(axes, BUMP_PANELS, strict=True):
        ax.plot(ok[col], ok["bump_travel_mm"], lw=1.4)
        ax.set_xlabel(label, fontsize=9)
        ax.set_ylabel("bump travel [mm] (contact point)", fontsize=8)
        ax.grid(True, alpha=0.4)
    return _save_titled(fig, Path(out_dir) / "kinematics.png", title or "Kinematics over bump travel")


def steering_figure(df, out_dir, title="") -> Path:
    """The rack sweep: toe and camber of both wheels, Ackermann and turning radius."""
    panels = [("toe", "toe [deg] (+ in)"), ("camber", "camber [deg]")]
    optional = (("ackermann_pct", "Ackermann [%]"), ("turning_radius_mm", "turning radius [mm]"))
    extra = [(c, label) for c, label in optional if c in df]
    fig, axes = _grid(1, len(panels) + len(extra), (4.2 * (len(panels) + len(extra)), 4.2))
    ok = df[df["converged"]]
    x = ok["rack_travel_mm"]
    for ax, (name, label) in zip(axes, panels, strict=False):
        ax.plot(x, ok[f"{name}_left_deg"], lw=1.4, label="left")
        ax.plot(x, ok[f"{name}_right_deg"], lw=1.4, label="right")
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    for ax, (col, label) in zip(axes[len(panels) :], extra, strict=True):
        ax.plot(x, ok[col], lw=1.4)
        ax.set_ylabel(label)
    for ax in axes:
        ax.set_xlabel("rack travel [mm] (+ toward +y)", fontsize=9)
        ax.grid(True, alpha=0.4)
    return _save_titled(fig, Path(out_dir) / "steering.png", title or "Steering: rack sweep")


def roll_figure(df, out_dir, title="") -> Path:
    """The roll sweep: camber and toe against the ground, roll-centre position."""
    fig, axes = _grid(1, 4, (16.8, 4.2))
    ok = df[df["converged"]]
    x = ok["roll_deg"]
    for ax, name, label in (
        (axes[0], "camber", "camber to ground [deg]"),
        (axes[1], "toe", "toe [deg] (+ in)"),
    ):
        ax.plot(x, ok[f"{name}_left_deg"], lw=1.4, label="left")
        ax.plot(x, ok[f"{name}_right_deg"], lw=1.4, label="right")
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    axes[2].plot(x, ok["roll_centre_y_mm"], lw=1.4)
    axes[2].set_ylabel("roll centre y [mm] (+ right)")
    axes[3].plot(x, ok["roll_centre_z_mm"], lw=1.4)
    axes[3].set_ylabel("roll-centre height [mm]")
    for ax in axes:
        ax.set_xlabel("body roll [deg] (+ right side up)", fontsize=9)
        ax.grid(True, alpha=0.4)
    return _save_titled(fig, Path(out_dir) / "roll.png", title or "Body roll on flat ground")
