"""Evaluate one configuration: design factors, rack-force curve and performance parameters."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from suspopt import corners
from suspopt.core.geometry import CONVENTIONS, DESIGN_FACTORS
from suspopt.errors import ProblemError
from suspopt.model.engine import engine_for
from suspopt.model.performance import CURVE_COLUMNS, PERFORMANCE, evaluate_batch, spp_function

__all__ = ["Result", "dense_curve", "engine_for", "evaluate", "performance_function"]


def bushing_notes(problem) -> list[str]:
    """The problem's bushings, where it has some (front or rear): how the load case takes them."""
    rear = getattr(getattr(problem.load_case, "rear", None), "bushings", ())
    if not (getattr(problem, "bushings", ()) or rear):
        return []
    section = "12.6" if problem.load_case.kind == "axle" else "12.7"
    return [f"bushings: the corners in bushings are compliant, their deflections measured from the static "
            f"state at ay = 0 (docs/model.md §{section})"]  # fmt: skip


def factor_notes(suspension: str) -> list[str]:
    """Which roll centre and which trail the design factors are (there are two of each)."""
    spec = corners.get(suspension)
    kinematic = spec.roll_centre.startswith("the kinematic")
    return [
        f"roll_centre_height_mm is {spec.roll_centre}; `suspopt kinematics` prints "
        + ("the same one" if kinematic else "the kinematic one"),
        "castor_trail_mm is the ground castor trail (contact point to where the steering axis meets the "
        "ground); `suspopt kinematics` also prints Lotus' mechanical_trail_mm, its side-view distance "
        "to the axis (castor trail × cos castor)",
    ]


def finite_or_none(value) -> float | None:
    """``value`` as a float, or None where it is missing or not finite (for JSON and result dicts)."""
    return None if value is None or not math.isfinite(value) else float(value)


@dataclass
class Result:
    """The evaluation of one configuration.

    Attributes
    ----------
    design_factors : dict
        DESIGN_FACTORS names -> values [mm, deg].
    performance : dict
        PERFORMANCE names -> values; ``None`` where the evaluation failed.
    curve : pandas.DataFrame
        One row per grid ay: slip, rack force, per-wheel travel, strut length and loads, and
        ``converged`` per point (a point that failed is NaN there).
    converged : bool
    error : str
        Empty when converged; otherwise the cause (a design whose rack force is negative at
        every ay fails with :data:`~suspopt.model.performance.NOT_CENTRING`).
    centring : bool or None
        True where the rack force is positive (centring) at every grid ay above 0; False where it
        is not (a converged design whose force turns negative at high ay, or one that fails as not
        centring); None where the curve did not converge.
    """

    design_factors: dict
    performance: dict
    curve: pd.DataFrame
    converged: bool
    error: str = ""
    offsets: dict = field(default_factory=dict)
    convention: str = "iso"
    centring: bool | None = None
    notes: list = field(default_factory=list)  # which roll centre and trail (:func:`factor_notes`)

    @property
    def summary(self) -> str:
        """The notes and the status, as the command line prints them under the tables."""
        return "\n".join([*(f"note: {n}" for n in self.notes), self.status])

    @property
    def status(self) -> str:
        """One line: converged (saying so where the force is not centring at every ay) or FAILED."""
        if not self.converged:
            return f"FAILED: {self.error}"
        if self.centring is False:
            return "converged; not centring at every ay: the rack force turns negative at high ay (the curve)"
        return "converged"

    def to_dict(self) -> dict:
        return {
            "design_factors": dict(self.design_factors),
            "performance": dict(self.performance),
            "converged": bool(self.converged),
            "error": self.error,
            "centring": self.centring,
            "notes": list(self.notes),
        }


def evaluate(problem, offsets: dict | None = None, convention: str = "iso") -> Result:
    """Evaluate a problem, optionally with hardpoint offsets ``{"h3_dz_mm": 10, ...}``.

    A geometry that does not close, a solve that does not converge or an ay beyond the grip
    limit gives ``converged = False`` and the cause in ``error``; no NaN is returned as a value
    (failed values are ``None``).
    """
    if convention not in CONVENTIONS:
        raise ProblemError(f"convention: {convention!r} is not one of {', '.join(CONVENTIONS)}")
    offsets = dict(offsets or {})
    if problem.load_case.kind == "vehicle":
        return _evaluate_vehicle(problem, offsets, convention)
    engine = engine_for(problem)
    hp = problem.design_vector(offsets)[None, :]
    factors = engine.design_factors(hp, convention)[0]
    batch = evaluate_batch(engine, hp)
    curve = pd.DataFrame(batch.curves[0], columns=list(CURVE_COLUMNS))
    curve["converged"] = batch.point_ok[0]
    performance = {k: finite_or_none(v) for k, v in zip(PERFORMANCE, batch.performance[0], strict=True)}
    notes = factor_notes(problem.suspension) + bushing_notes(problem)
    _driver_columns(problem, curve)
    if bool(batch.converged[0]):
        _with_steering(problem, hp[0], curve, performance, notes)
    return Result(
        design_factors={k: finite_or_none(v) for k, v in zip(DESIGN_FACTORS, factors, strict=True)},
        performance=performance,
        curve=curve,
        converged=bool(batch.converged[0]),
        error=batch.errors[0],
        offsets=offsets,
        convention=convention,
        centring=None if batch.centring[0] is None else bool(batch.centring[0]),
        notes=notes,
    )


def _driver_columns(problem, curve: pd.DataFrame) -> None:
    """With a steering system the curve gains the driver's torque ``sw_torque_Nm`` and angle
    ``sw_angle_deg`` of the friction-free static curve (the centre of the friction band; the weave
    gives both branches). The whole car's graph angle, the pinion's, moves to ``pinion_angle_deg``."""
    from suspopt.model.weave import chain_for, static_columns

    chain = chain_for(problem)
    if chain is None:
        return
    force, zero = curve["rack_force_N"], np.zeros(len(curve))
    if "rack_travel_mm" in curve:  # the whole car
        curve["pinion_angle_deg"] = curve["sw_angle_deg"]
        columns = static_columns(chain, force, curve["rack_travel_mm"], curve["pinion_angle_deg"])
    else:  # the axle holds its rack: pinion angle 0, the steering-wheel angle is the twist
        columns = static_columns(chain, force, zero, zero)
    for k, v in columns.items():
        curve[k] = v


def _with_steering(problem, hp, curve: pd.DataFrame, performance: dict, notes: list) -> None:
    """With a steering system the performance gains the weave's characteristic values (docs/model.md,
    "Steering system and weave"): the axle's torque values, the whole car's all."""
    from suspopt.model.weave import NEED_PINION, chain_for, characteristic_performance

    if chain_for(problem) is None:
        return
    values, weave_notes = characteristic_performance(problem, hp)
    if "rack_travel_mm" not in curve:  # the axle's pinion angle is held: those values are not its own
        values = {k: v for k, v in values.items() if k not in NEED_PINION}
    performance.update({k: finite_or_none(v) for k, v in values.items()})
    notes += [f"weave: {n}" for n in weave_notes]


@dataclass
class VehicleOutcome:
    """A whole car's curve (a table per ay) and what it gives: performance (None where failed),
    ``converged``, ``error`` and ``centring``, as :func:`evaluate` and the sweep report them."""

    curve: pd.DataFrame
    performance: dict
    converged: bool
    error: str
    centring: bool | None
    notes: list = field(default_factory=list)  # why an SPP is missing; a maximum at the curve's end


def vehicle_outcome(problem, hp, curve=None) -> VehicleOutcome:
    """The whole car's curve and performance for front hardpoints ``hp`` [m]
    (:mod:`suspopt.model.vehicle`), from its :func:`~suspopt.model.vehicle.vehicle_curve` if
    solved already (``curve``)."""
    from suspopt.model.vehicle import vehicle_curve

    curve = vehicle_curve(problem, hp) if curve is None else curve
    table = pd.DataFrame(np.column_stack([curve.ay_mps2, *curve.columns.values()]),
                         columns=["ay_mps2", *curve.columns])  # fmt: skip
    table["converged"] = curve.converged
    _driver_columns(problem, table)
    return VehicleOutcome(table, *vehicle_summary(curve), notes=_spp_notes(curve))


def vehicle_summary(curve) -> tuple:
    """(performance, converged, error, centring) of a whole car's solved curve, as
    :class:`VehicleOutcome` holds them: the performance None where the curve failed."""
    from suspopt.model.vehicle import VEHICLE_PERFORMANCE

    converged = bool(curve.converged.all()) and bool(curve.performance)
    perf = {**curve.performance, "grip_limit_mps2": curve.grip_limit_mps2}
    if not curve.converged.any():
        error = "no equilibrium of the whole car at ay = 0 (straight ahead)"
    elif not curve.converged.all():
        bad = curve.ay_mps2[~curve.converged][0]
        error = f"no equilibrium of the whole car at ay = {bad:.6g} m/s² (beyond its grip limit?)"
    else:
        error = ""
    return (
        {k: finite_or_none(perf.get(k)) if converged else None for k in VEHICLE_PERFORMANCE},
        converged,
        error,
        None if not converged else bool((curve.columns["rack_force_N"][1:] > 0).all()),
    )


def _evaluate_vehicle(problem, offsets: dict, convention: str) -> Result:
    """:func:`evaluate` of a whole-car problem: the front corner's design factors and the whole
    car's curve and on-centre performance (:func:`vehicle_outcome`)."""
    from suspopt.core import maths as m
    from suspopt.model.axle import AxleGraph, design_factor_expressions

    hp = problem.design_vector(offsets)  # the front hardpoints, then its bushing rates' factors
    front = AxleGraph(problem)  # the front corner's geometry only: its design factors
    factors = m.to_numpy(
        m.Function("factors", [front.hp], [design_factor_expressions(front, convention)])(hp)
    ).ravel()
    out = vehicle_outcome(problem, hp)
    if out.converged:
        _with_steering(problem, hp, out.curve, out.performance, out.notes)
    return Result(
        design_factors={k: finite_or_none(v) for k, v in zip(DESIGN_FACTORS, factors, strict=True)},
        performance=out.performance,
        curve=out.curve,
        converged=out.converged,
        error=out.error,
        offsets=offsets,
        convention=convention,
        centring=out.centring,
        notes=factor_notes(problem.suspension) + bushing_notes(problem) + out.notes,
    )


def _spp_notes(curve) -> list[str]:
    """Why a whole car's SPP is missing, and where its maximum rack force lies if at the curve's end."""
    notes = [f"{k} failed: {why}" for k, why in curve.failures.items()]
    if curve.maximum_at == "end":
        notes.append("the maximum rack force is at the curve's last ay: the force still rises there")
    return notes


def dense_curve(problem, offsets: dict | None = None, points: int = 121) -> pd.DataFrame:
    """Rack force and slip on a fine ay grid, for plots.

    Failed points are dropped; how many is in ``attrs["failed_points"]``, for the figure to say.
    A whole car's slip is its front axle's mean slip angle, its grid the one its curve ends on.
    """
    hp = problem.design_vector(offsets)
    if problem.load_case.kind == "vehicle":
        return _dense_vehicle_curve(problem, hp, points)
    engine = engine_for(problem)
    ay = np.linspace(0.0, min(problem.load_case.ay_max_mps2, engine.slip.grip_limit_mps2), points)
    batch = engine.points(np.repeat(hp[None, :], points, axis=0), ay)
    df = pd.DataFrame(
        {"ay_mps2": ay, "slip_deg": batch.column("slip_deg"), "rack_force_N": batch.column("rack_force_N")}
    )
    kept = df[batch.ok].reset_index(drop=True)
    kept.attrs["failed_points"] = int((~batch.ok).sum())
    return kept


def _dense_vehicle_curve(problem, hp, points: int) -> pd.DataFrame:
    from suspopt.model.vehicle import front_slip_deg, graph_for, vehicle_grid

    end = vehicle_grid(problem, hp)[0][-1]  # the grid only: no curve, no SPPs solved for it
    curve = graph_for(problem).solve(hp, np.linspace(0.0, end, points), grip=False, performance=False)
    c, ok = curve.columns, curve.converged
    df = pd.DataFrame({"ay_mps2": curve.ay_mps2, "slip_deg": front_slip_deg(c),
                       "rack_force_N": c["rack_force_N"]})  # fmt: skip
    kept = df[ok].reset_index(drop=True)
    kept.attrs["failed_points"] = int((~ok).sum())
    return kept


def performance_function(problem):
    """The chain hardpoints -> performance as one CasADi Function ``(hp [m], ay guess)``.

    Differentiable in the hardpoints and mappable (``.map(n, "thread", k)``); see
    :func:`suspopt.model.performance.spp_function`. ``problem.design_vector()`` is the base ``hp``.
    """
    return spp_function(engine_for(problem))
