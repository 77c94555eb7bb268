"""The whole car in a steady turn, ``[load_case] type = "vehicle"``: its data.

The front corner, its tyre and its loaded radius are the problem's own (``[suspension]``,
``[hardpoints]``, ``[tyre]``, ``[vehicle] loaded_radius_mm``), as for the front axle of
``"axle"``; the load case adds the rest of the car: the whole car's mass and centre of gravity
(:class:`Car`, the ``[vehicle]`` table), each axle's spring and anti-roll bar
(:class:`AxleSetup`, ``[front]`` and ``[rear]``), the rear corner with its own tyre
(:class:`RearAxle`, ``[rear]``) and the steering system (:class:`~suspopt.loadcases.steering.Steering`,
``[steering]``, which the front axle may give too).
Lengths are kept in the units of the file's keys (mm); the graph converts them.

Every class is frozen and hashable: the load case is part of the problem's model key, so two
problems with the same car share one compiled graph.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from suspopt import corners
from suspopt.core.validate import finite
from suspopt.corners.compliance import check_bushings
from suspopt.errors import ProblemError
from suspopt.loadcases.steering import Steering as Steering  # [steering], shared with the front axle

DEFAULT_SPEED_KPH = 100.0


@dataclass(frozen=True)
class Car:
    """The ``[vehicle]`` table of a whole-car problem.

    ``cog_behind_front_axle_mm`` is the horizontal distance a of the centre of gravity behind the
    front wheel centres (x rearward), ``wheelbase_mm`` L the distance from the front to the rear
    wheel centres (checked against the rear corner's wheel centre within 1 mm by the problem);
    ``loaded_radius_mm`` is the front wheels' (the rear's is in ``[rear]``).
    """

    mass_kg: float
    cog_height_mm: float
    cog_behind_front_axle_mm: float
    wheelbase_mm: float
    loaded_radius_mm: float
    speed_kph: float = DEFAULT_SPEED_KPH

    KEYS: ClassVar[tuple] = (
        "mass_kg", "cog_height_mm", "cog_behind_front_axle_mm", "wheelbase_mm", "loaded_radius_mm",
        "speed_kph",
    )  # fmt: skip
    REQUIRED: ClassVar[frozenset] = frozenset(KEYS) - {"speed_kph"}

    def __post_init__(self):
        finite("vehicle.mass_kg", self.mass_kg, low=0, low_open=True, high=1e5)
        finite("vehicle.cog_height_mm", self.cog_height_mm, low=0, low_open=True, high=5000)
        finite("vehicle.wheelbase_mm", self.wheelbase_mm, low=500, high=10000)
        finite("vehicle.cog_behind_front_axle_mm", self.cog_behind_front_axle_mm, low=0, low_open=True)
        if self.cog_behind_front_axle_mm >= self.wheelbase_mm:
            raise ProblemError(
                f"vehicle.cog_behind_front_axle_mm: the centre of gravity must lie between the axles "
                f"(< wheelbase_mm = {self.wheelbase_mm:g}), got {self.cog_behind_front_axle_mm:g}"
            )
        finite("vehicle.loaded_radius_mm", self.loaded_radius_mm, low=50, high=1000)
        finite("vehicle.speed_kph", self.speed_kph, low=0, low_open=True, high=400)

    @classmethod
    def table_keys(cls) -> set:
        return set(cls.KEYS)

    @classmethod
    def from_toml(cls, table: dict) -> Car:
        for k in sorted(cls.REQUIRED):
            if k not in table:
                raise ProblemError(f"vehicle.{k}: missing (a whole-car problem needs {', '.join(cls.KEYS)})")
        return cls(**{k: finite(f"vehicle.{k}", table[k]) for k in cls.KEYS if k in table})

    @property
    def speed_mps(self) -> float:
        return self.speed_kph / 3.6


@dataclass(frozen=True)
class AxleSetup:
    """An axle's coil springs (one per corner, acting along its held coordinate: the McPherson
    strut, the double wishbone's damper) and its anti-roll bar.

    ``spring_free_length_mm`` None is ``spring_preload = "design"``: the preload that makes the
    design pose the static equilibrium. ``anti_roll_bar_Nm_per_deg`` is the bar's roll stiffness
    at the wheels: equal and opposite vertical forces on the two contact points, proportional to
    the difference of their travels relative to the body.
    """

    spring_rate_N_per_mm: float
    spring_free_length_mm: float | None = None
    anti_roll_bar_Nm_per_deg: float = 0.0

    def __post_init__(self):
        finite("spring_rate_N_per_mm", self.spring_rate_N_per_mm, low=0, low_open=True, high=1e9)
        if self.spring_free_length_mm is not None:
            finite("spring_free_length_mm", self.spring_free_length_mm, low=0, low_open=True, high=5000)
        finite("anti_roll_bar_Nm_per_deg", self.anti_roll_bar_Nm_per_deg, low=0, high=1e12)


@dataclass(frozen=True)
class RearAxle:
    """The rear corner (left; the right is its mirror image), its tyre, its loaded radius and its
    springs and bar. ``steered = false``: its inner track-rod point is fixed to the body (a toe
    link). ``hardpoints_mm`` is a tuple of ``(name, (x, y, z))`` pairs, in the problem's frame.
    ``bushings``: the rear corner's :class:`~suspopt.corners.compliance.Bushing` s
    (``[rear.bushings.JOINT]``, docs/model.md §12.7); none: the rigid corner."""

    suspension: str
    hardpoints_mm: tuple
    tyre: object  # a TyreModel
    loaded_radius_mm: float
    setup: AxleSetup
    static_camber_deg: float = 0.0
    static_toe_deg: float = 0.0
    bushings: tuple = ()

    def __post_init__(self):
        finite("rear.loaded_radius_mm", self.loaded_radius_mm, low=50, high=1000)
        try:
            check_bushings(self.bushings, self.suspension, corners.get(self.suspension, "rear.type").label)
        except ProblemError as exc:  # check_bushings names its keys bushings.JOINT
            raise ProblemError(f"rear.{exc}") from None

    @property
    def points_mm(self) -> dict:
        return {name: tuple(p) for name, p in self.hardpoints_mm}
