"""Targets files of the inverse design: what to hit, what to respect, where to search.

A targets file (TOML) has up to three tables. ``[targets]`` names quantities (design factors and
steering performance parameters, :data:`QUANTITIES`) with a value to hit (``value``, optional
``weight``) or a range to stay in (``min``/``max``); ``[constraints]`` holds ranges only; and
``[design_space]`` gives each hardpoint offset the inverse design may move its bounds in mm
(default: the thesis' eight offsets at +-10 mm), and each bushing rate it may change
(``h1_radial_pct``, for a problem with that bushing) its bounds in % of the file's rate. A range
may carry a scatter requirement under hardpoint tolerances (``sigmas = k``: the band q +- k sigma
inside the range; ``sigma_max``). Every mistake is one :class:`~suspopt.errors.ProblemError` that
names the file and the key. :mod:`suspopt.studies.optimise.inverse` solves for them;
:mod:`suspopt.studies.optimise.pareto` reuses them as constraints.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

from suspopt.corners.hardpoints import ALL_OFFSETS, THESIS_FACTORS, parse_offset_name, parse_rate_name
from suspopt.errors import ProblemError
from suspopt.io.files import read_toml_file
from suspopt.model.performance import QUANTITIES
from suspopt.model.vehicle import VEHICLE_PERFORMANCE
from suspopt.model.weave import AXLE_CHARACTERISTIC, CHARACTERISTIC

DEFAULT_RANGE_MM = 10.0  # half-width of a design-space offset the file does not bound
MAX_RATE_PCT = 900.0  # a bushing rate's upper bound in a design space: ten times the file's rate
FEAS_TOL = 1e-6  # scaled constraint violation accepted as feasible
# every name a file may give: the problem's load case says which of them it has (nlp.check_quantities)
CAR_ONLY = tuple(n for n in VEHICLE_PERFORMANCE if n not in QUANTITIES)
NAMES = QUANTITIES + CAR_ONLY + tuple(CHARACTERISTIC)
MAX_QUANTITIES = ("max_rack_force_N", "slip_at_max_deg", "ay_at_max_mps2")  # of the curve's maximum
# The NLP imposes a range this part of its scale inside each end (nlp.RANGE_MARGIN = 1e-8), so a
# range narrower than this leaves IPOPT an empty interval: refused, with the value target offered
MIN_RANGE_REL = 1e-6
# Plausible sizes of a quantity by its unit (the end of its name): a target beyond them is a typo
# (1e300 N, 1 km of scrub), not a car. The longest matching suffix decides.
PLAUSIBLE_BY_UNIT = (
    ("_N_per_deg", 1e6, "N/deg"), ("_N_per_mps2", 1e6, "N/(m/s²)"), ("_deg", 90.0, "deg"),
    ("_mm", 2000.0, "mm"), ("_mps2", 100.0, "m/s²"), ("_N", 1e6, "N"),
)  # fmt: skip
MAX_SIGMAS = 10.0  # a band of more standard deviations than this is no tolerance requirement
MAX_WEIGHT = 1e6


@dataclass(frozen=True)
class Target:
    """One target or constraint; ``sigmas`` and ``sigma_max`` are its scatter requirement.

    ``sigmas = k``: the band q +- k sigma must lie inside [low, high]; ``sigma_max``: the
    first-order standard deviation of q under the tolerances must not exceed it.
    """

    name: str
    value: float | None = None
    weight: float = 1.0
    low: float | None = None
    high: float | None = None
    sigmas: float | None = None
    sigma_max: float | None = None

    @property
    def is_value(self) -> bool:
        return self.value is not None

    @property
    def is_robust(self) -> bool:
        return self.sigmas is not None or self.sigma_max is not None

    @property
    def has_range(self) -> bool:
        return self.low is not None or self.high is not None

    @property
    def scale(self) -> float:
        ref = self.value if self.is_value else (self.high if self.high is not None else self.low)
        return max(abs(ref), 1e-3) if ref is not None else 1.0


@dataclass(frozen=True)
class Targets:
    """Targets, constraints and design space of an inverse design."""

    targets: tuple
    constraints: tuple
    design_space: dict  # offset name -> (low_mm, high_mm)
    source: str = "<memory>"
    named_space: tuple = ()  # the offsets the file itself names in [design_space]

    @property
    def robust(self) -> tuple:
        """The targets and constraints with a scatter requirement (sigmas or sigma_max)."""
        return tuple(t for t in self.targets + self.constraints if t.is_robust)


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def did_you_mean(name: str, choices) -> str:
    """A hint naming the closest of ``choices`` to a misspelt ``name`` ("" if none is close)."""
    close = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _kind(value) -> str:
    """A TOML value's type in the file's words, for messages."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return f"the number {value!r}"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, list):
        return "an array"
    return type(value).__name__


def _table(doc: dict, key: str, what: str) -> dict:
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise ProblemError(f"{key}: expected a table [{key}] of {what}, got {_kind(value)}")
    return value


def plausible_limit(name: str) -> tuple[float, str]:
    """The largest plausible magnitude of quantity ``name`` and its unit."""
    for suffix, limit, unit in PLAUSIBLE_BY_UNIT:
        if name.endswith(suffix):
            return limit, unit
    return 1e6, ""


def _plausible(where: str, name: str, value: float) -> float:
    limit, unit = plausible_limit(name)
    if abs(value) > limit:
        raise ProblemError(f"{where}: {value:g} {unit} is beyond the plausible +-{limit:g} {unit} of {name}")
    return value


def _range(where: str, spec, keys=("min", "max"), name: str = "") -> tuple[float | None, float | None]:
    if not isinstance(spec, dict) or not spec:
        raise ProblemError(f"{where}: expected a number, {{value = ...}} or a range {{min = ..., max = ...}}")
    unknown = sorted(set(spec) - set(keys))
    if unknown:
        raise ProblemError(
            f"{where}: unknown key {unknown[0]!r} (expected {', '.join(keys)})"
            f"{did_you_mean(unknown[0], keys)}"
        )
    lo, hi = spec.get("min"), spec.get("max")
    for k, v in (("min", lo), ("max", hi)):
        if v is not None and not _is_number(v):
            raise ProblemError(f"{where}.{k}: must be a finite number, got {v!r}")
    if lo is not None and hi is not None and lo > hi:
        raise ProblemError(f"{where}: empty range, min = {lo:g} > max = {hi:g}")
    if lo is not None and hi is not None:
        width = MIN_RANGE_REL * max(abs(hi), abs(lo), 1e-3)
        if hi - lo <= width:
            raise ProblemError(
                f"{where}: min = {lo:g} and max = {hi:g} leave no room (a range must be wider than "
                f"{width:.3g}); to hit one value give {{value = {lo:g}}}"
            )
    if name:
        for k, v in (("min", lo), ("max", hi)):
            if v is not None:
                _plausible(f"{where}.{k}", name, v)
    return (None if lo is None else float(lo)), (None if hi is None else float(hi))


def _quantity(where: str, name: str):
    if name not in NAMES:
        raise ProblemError(
            f"{where}.{name}: no such quantity{did_you_mean(name, NAMES)} (targets and "
            f"constraints take design factors and performance parameters: {', '.join(QUANTITIES)}; "
            f"of a whole car also {', '.join(CAR_ONLY)}; with a steering system in [steering] also "
            f"{', '.join(AXLE_CHARACTERISTIC)}, and of a whole car "
            f"{', '.join(k for k in CHARACTERISTIC if k not in AXLE_CHARACTERISTIC)})"
        )


SCATTER_KEYS = ("sigmas", "sigma_max")
SCATTER_HINT = "; a scatter requirement takes sigmas (with a range) or sigma_max"


def _scatter(where: str, spec: dict) -> tuple[dict, float | None, float | None]:
    """The spec without its scatter keys, and their values (None when absent), checked."""
    rest = {k: v for k, v in spec.items() if k not in SCATTER_KEYS}
    found = []
    for key in SCATTER_KEYS:
        v = spec.get(key)
        if v is not None and not _is_number(v):
            raise ProblemError(f"{where}.{key}: must be a finite number, got {v!r}")
        if v is not None and v <= 0:
            raise ProblemError(f"{where}.{key}: must be > 0, got {v:g}")
        if v is not None and key == "sigmas" and v > MAX_SIGMAS:
            raise ProblemError(f"{where}.sigmas: at most {MAX_SIGMAS:g} standard deviations, got {v:g}")
        if v is not None and key == "sigma_max":
            _plausible(f"{where}.sigma_max", where.rpartition(".")[2], v)
        found.append(None if v is None else float(v))
    return rest, found[0], found[1]


def _unknown(where: str, key: str, expected: tuple) -> ProblemError:
    return ProblemError(
        f"{where}: unknown key {key!r} (expected {', '.join(expected)})"
        f"{did_you_mean(key, expected + SCATTER_KEYS)}{SCATTER_HINT}"
    )


def _target(name: str, spec) -> Target:
    where = f"targets.{name}"
    if isinstance(spec, int | float) and not isinstance(spec, bool):
        if not math.isfinite(spec):
            raise ProblemError(f"{where}: must be a finite number, got {spec}")
        return Target(name, value=_plausible(where, name, float(spec)))
    if not isinstance(spec, dict):
        raise ProblemError(f"{where}: expected a number, {{value = ...}} or a range {{min = ..., max = ...}}")
    spec, sigmas, sigma_max = _scatter(where, spec)
    if "value" in spec:
        extra = sorted(set(spec) - {"value", "weight"})
        if extra:
            raise ProblemError(
                f"{where}: a value target takes only value and weight, not {extra[0]!r}"
                f"{did_you_mean(extra[0], ('value', 'weight', *SCATTER_KEYS))}"
                " (and sigma_max, a scatter requirement)"
            )
        if sigmas is not None:
            raise ProblemError(
                f"{where}.sigmas: a band of sigmas standard deviations needs a range "
                f"{{min = ..., max = ..., sigmas = ...}}; a value target takes sigma_max"
            )
        value, weight = spec["value"], spec.get("weight", 1.0)
        for k, v in (("value", value), ("weight", weight)):
            if not _is_number(v):
                raise ProblemError(f"{where}.{k}: must be a finite number, got {v!r}")
        if weight <= 0:
            raise ProblemError(f"{where}.weight: must be > 0, got {weight:g}")
        if weight > MAX_WEIGHT:
            raise ProblemError(f"{where}.weight: must be <= {MAX_WEIGHT:g}, got {weight:g}")
        _plausible(f"{where}.value", name, float(value))
        return Target(name, value=float(value), weight=float(weight), sigma_max=sigma_max)
    if "weight" in spec:
        # a range is imposed as a constraint, so a weight would have nothing to weigh
        raise ProblemError(
            f"{where}.weight: a range is a hard constraint and takes no weight; give "
            f"{{value = ..., weight = ...}} for a weighted target"
        )
    return _ranged(where, name, spec, sigmas, sigma_max, ("value", "weight", "min", "max"))


def _ranged(where, name, spec, sigmas, sigma_max, keys) -> Target:
    """A range target or constraint, perhaps with a scatter requirement (spec without it)."""
    unknown = sorted(set(spec) - set(keys))
    if unknown:
        raise _unknown(where, unknown[0], keys)
    if not spec and sigma_max is None and sigmas is None:
        raise ProblemError(f"{where}: expected a number, {{value = ...}} or a range {{min = ..., max = ...}}")
    lo, hi = _range(where, spec, keys=keys, name=name) if spec else (None, None)
    if lo is None and hi is None:
        if sigmas is not None:
            raise ProblemError(f"{where}.sigmas: a band of sigmas standard deviations needs a min or a max")
        if sigma_max is None:
            raise ProblemError(f"{where}: give a value or at least one of min, max")
    return Target(name, low=lo, high=hi, sigmas=sigmas, sigma_max=sigma_max)


def targets_from_dict(doc: dict, source: str = "<memory>", require_targets: bool = True) -> Targets:
    """Targets from a parsed targets file; a :class:`ProblemError` names ``source`` and the key.

    ``require_targets=False`` accepts a file without targets (constraints and a design space
    only, as a Pareto front takes it).
    """
    try:
        tables = ("targets", "constraints", "design_space")
        unknown = sorted(set(doc) - set(tables))
        if unknown:
            raise ProblemError(
                f"{unknown[0]}: unknown table (expected targets, constraints, design_space)"
                f"{did_you_mean(unknown[0], tables)}"
            )
        targets = []
        for name, spec in _table(doc, "targets", "quantities and their targets").items():
            _quantity("targets", name)
            targets.append(_target(name, spec))
        constraints = []
        for name, spec in _table(doc, "constraints", "quantities and their ranges").items():
            _quantity("constraints", name)
            where = f"constraints.{name}"
            if isinstance(spec, dict) and ("value" in spec or "weight" in spec):
                raise ProblemError(f"{where}: a constraint is a range {{min = ..., max = ...}}")
            if not isinstance(spec, dict) or not spec:
                _range(where, spec)  # the range's own message
            rest, sigmas, sigma_max = _scatter(where, spec)
            if not rest and sigma_max is None:
                raise ProblemError(
                    f"{where}: give at least one of min, max"
                    + (" for the band of sigmas" if sigmas is not None else "")
                )
            constraints.append(_ranged(where, name, rest, sigmas, sigma_max, ("min", "max")))
        if not targets and require_targets:
            raise ProblemError("targets: no targets given")
        space = {f: (-DEFAULT_RANGE_MM, DEFAULT_RANGE_MM) for f in THESIS_FACTORS}
        for name, bounds in _table(doc, "design_space", "offsets and their [low, high] in mm").items():
            rate = parse_rate_name(name) is not None  # a bushing rate's change [%]: the problem checks it
            if not rate:
                try:
                    parse_offset_name(name)
                except ProblemError:
                    raise ProblemError(
                        f"design_space.{name}: not an offset name (hN_dx_mm, hN_dy_mm, hN_dz_mm)"
                        f"{did_you_mean(name, ALL_OFFSETS)} (nor a bushing rate, JOINT_radial_pct or "
                        "JOINT_axial_pct)"
                    ) from None
            unit = "% of the rate" if rate else "mm"
            ok = isinstance(bounds, list) and len(bounds) == 2
            ok = ok and all(_is_number(b) for b in bounds)
            if not ok:
                raise ProblemError(f"design_space.{name}: expected [low, high] in {unit}, got {bounds!r}")
            lo, hi = float(bounds[0]), float(bounds[1])
            if lo > hi:
                raise ProblemError(f"design_space.{name}: empty range, low = {lo:g} > high = {hi:g}")
            if rate and lo <= -100:
                raise ProblemError(
                    f"design_space.{name}: low = {lo:g} % would take the rate to or below zero; "
                    "give low > -100"
                )
            if rate and hi > MAX_RATE_PCT:
                raise ProblemError(
                    f"design_space.{name}: high = {hi:g} % is beyond {MAX_RATE_PCT:g} % (ten times the rate)"
                )
            if not rate and max(abs(lo), abs(hi)) > 50:
                raise ProblemError(f"design_space.{name}: bounds beyond +-50 mm leave the model's validity")
            space[name] = (lo, hi)
        named = tuple(_table(doc, "design_space", "offsets and their [low, high] in mm"))
        return Targets(tuple(targets), tuple(constraints), space, source, named)
    except ProblemError as exc:
        raise ProblemError(f"{source}: {exc}") from None


def for_suspension(targets: Targets, suspension: str) -> Targets:
    """The targets with the design space of the problem's suspension type.

    A targets file does not know the corner it will be used on, so its default design space is
    the thesis' eight offsets at +-10 mm. On a double wishbone those defaults give way to its own
    default factors; an offset the file names must belong to the problem's type.
    """
    from dataclasses import replace

    from suspopt.corners.hardpoints import check_offsets_fit, default_factors

    moves = [k for k in targets.design_space if parse_rate_name(k) is None]  # the rates: TargetNlp
    if default_factors(suspension) == THESIS_FACTORS:
        check_offsets_fit(moves, suspension, f"{targets.source}: design_space")
        return targets
    default = (-DEFAULT_RANGE_MM, DEFAULT_RANGE_MM)
    space = {f: default for f in default_factors(suspension)}
    named = {
        k: v for k, v in targets.design_space.items()
        if k in targets.named_space or not (k in THESIS_FACTORS and v == default)
    }  # fmt: skip
    check_offsets_fit([k for k in named if k in moves], suspension, f"{targets.source}: design_space")
    space.update(named)
    return replace(targets, design_space=space)


def load_targets(path, require_targets: bool = True) -> Targets:
    """Read a targets file (TOML); every mistake is one :class:`ProblemError` naming file and key."""
    source = str(path)
    doc = read_toml_file(path, "targets file")
    return targets_from_dict(doc, source, require_targets)
