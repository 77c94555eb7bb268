"""The whole car's quantities as symbolic expressions of the front hardpoints, for the optimisers.

What the inverse design and the Pareto fronts need of a ``[load_case] type = "vehicle"``
problem, in the shape :class:`~suspopt.studies.optimise.nlp.TargetNlp` reads it from the axle's
engine: the front corner's design factors, the car's state at an ay (Newton continued from the
design state in :data:`STEPS` equal steps of ay, every step the graph's rootfinder, so the
derivatives are the implicit-function theorem's at the last), the rack force, its slope and the
front slip at an ay (the maximum's stationarity condition), the window rates, and the on-centre
performance from the tangent at ay = 0, each the same formula as the forward model's
(:meth:`~suspopt.model.vehicle.VehicleGraph.performance_of`). The forward model itself is
:func:`~suspopt.model.vehicle_batch.evaluate_vehicle_batch`; the optimiser checks its every
solution against it. The grip limit is found by search, not by an equation of the graph, so it
cannot be a target (:data:`NOT_SYMBOLIC`).
"""

from __future__ import annotations

import numpy as np

from suspopt.core import maths as m
from suspopt.core.geometry import DESIGN_FACTORS
from suspopt.model import vehicle
from suspopt.model.vehicle import OUT, front_slip_deg, graph_for, vehicle_grid
from suspopt.model.vehicle_batch import evaluate_vehicle_batch, front_factors_for
from suspopt.model.weave import AY_01G, CHARACTERISTIC, G

STEPS = 4  # equal steps of ay from the design state to the state at an ay (2 suffice on thesis_vehicle)
NOT_SYMBOLIC = ("grip_limit_mps2",)
# the performance computed at ay = 0 from the tangent (VehicleGraph.performance_of)
ON_CENTRE = (
    "understeer_gradient_deg_per_g", "road_wheel_understeer_gradient_deg_per_g",
    "steering_sensitivity_g_per_100deg", "roll_gradient_deg_per_g", "front_roll_stiffness_share",
    "overall_steering_ratio",
)  # fmt: skip


class VehicleTargetModel:
    """The symbolic whole car of one problem (its front hardpoints an input)."""

    def __init__(self, problem):
        self.problem = problem
        self.graph = g = graph_for(problem)
        self.n_hp = g.n_hp
        self.quantities = DESIGN_FACTORS + tuple(vehicle.VEHICLE_PERFORMANCE)
        self.symbolic = tuple(q for q in self.quantities if q not in NOT_SYMBOLIC)
        self.weave_names = CHARACTERISTIC  # the weave's values in closed form (with a steering system)
        self.factor_functions = front_factors_for(problem, compiled=False).functions  # symbolic in hp
        case = problem.load_case
        if case.ay_max_mps2 is not None:
            self.grid = case.grid_mps2()
        else:  # "grip": the base design's own grid, which ends just below its grip limit
            self.grid = vehicle_grid(problem, problem.design_vector())[0]
        self.ay_max = float(self.grid[-1])
        win = problem.performance
        self.windows = {"on_centre_rate": win.on_centre_window_mps2, "drop_rate": win.drop_window_mps2}
        units = ("N_per_deg", "N_per_mps2")
        self.rate_names = {*ON_CENTRE, *(f"{w}_{u}" for w in self.windows for u in units)}

    def state(self, hp, ay):
        """The unknowns at ay (symbolic), continued from the design state in STEPS steps."""
        g = self.graph
        z = g.design_guess(hp)
        for k in range(1, STEPS + 1):
            z = g.rootfinder(z, ay * (k / STEPS), hp)
        return z

    def _at(self, hp, ay):
        """The outputs at ay and their rates d/day, each by name (symbolic): one state for both."""
        z = self.state(hp, ay)
        return OUT.unpack(self.graph.outputs(z, ay, hp)[0]), OUT.unpack(self.graph.tangent(z, ay, hp)[1])

    def max_condition(self, hp, ay) -> dict:
        """Rack force, the front axle's mean slip and dF_rack/day at ay (symbolic)."""
        out, d = self._at(hp, ay)
        return {"rack_force_N": out["rack_force_N"], "slip_deg": front_slip_deg(out),
                "slope_N_per_mps2": d["rack_force_N"]}  # fmt: skip

    def rates(self, hp) -> dict:
        """The window rates and the on-centre performance at ay = 0 (symbolic); a window end at
        ay = 0 reads the state the on-centre performance solved."""
        from suspopt.model.performance import window_rates

        g = self.graph
        out0, d0 = self._at(hp, 0.0)
        values = g.performance_of(d0, g.design_rates(hp), m.fabs)
        for name, window in self.windows.items():
            ends = [out0 if a == 0.0 else self._at(hp, a)[0] for a in window]
            (f0, s0), (f1, s1) = ((o["rack_force_N"], front_slip_deg(o)) for o in ends)
            values.update({f"{name}_{u}": v for u, v in window_rates(f0, f1, s0, s1, window).items()})
        return values

    def _branch(self, chain, at, direction: float, mirror: float = 1.0) -> dict:
        """The steering chain on one weave branch at ay >= 0 (symbolic) of the car's outputs there
        and their rates (``at``, :meth:`_at`): the driver's torque and angle and their slopes per g,
        as :func:`~suspopt.model.weave.branch_rows` takes them; ``mirror`` -1 reads the branch at
        -ay (F, x, θ odd)."""
        out, d = at
        names = ("rack_force_N", "rack_travel_mm", "sw_angle_deg")  # sw_angle_deg: the pinion's
        f, x, a = (mirror * out[k] for k in names)
        _, sw, angle, _, gt, gd = chain.function(f, x, a, direction)
        df, dx, da = (d[k] for k in names)
        return {"torque": sw, "angle": angle, "torque_slope": G * (gt[0] * df + gt[1] * dx),
                "angle_slope": G * (gd[0] * df + gd[1] * dx + gd[2] * da)}  # fmt: skip

    def characteristic_expressions(self, chain, hp, names, ay0_guess: float) -> dict:
        """The weave's characteristic values ``names`` of the whole car as expressions of the front
        hardpoints ``hp`` (symbolic): :func:`~suspopt.model.weave.characteristic_values` of the
        weave's marked rows, each row the chain on the car's state at its ay. The rack travel and
        the pinion angle are the graph's, so the ratio table and the twist enter; the ay at 0 N·m
        is the root of the unwinding branch's torque (a nested rootfinder from ``ay0_guess``
        [m/s²], differentiable by the implicit-function theorem)."""
        from suspopt.model.performance import NESTED_MAX_ITER, NESTED_TOL

        out = {}
        if set(names) - {"ay_at_0Nm_g", "sw_torque_deadband_deg"}:
            # a state per branch: one shared by both moves the Jacobian's last bits (its sums' order)
            zero, tenth = ([self._branch(chain, self._at(hp, ay), d) for d in (1.0, -1.0)]
                           for ay in (0.0, AY_01G))  # fmt: skip

            def mean(rows, value):  # the mean over the two branches
                return (value(rows[0]) + value(rows[1])) / 2

            up, down = zero
            out["sw_torque_at_0g_Nm"] = (up["torque"] - down["torque"]) / 2
            out["sw_torque_gradient_at_0g_Nm_per_g"] = mean(zero, lambda r: r["torque_slope"])
            out["sw_hysteresis_deg"] = up["angle"] - down["angle"]
            out["sw_sensitivity_at_0g_g_per_100deg"] = mean(zero, lambda r: 100 / r["angle_slope"])
            out["sw_stiffness_at_0g_Nm_per_deg"] = mean(zero, lambda r: r["torque_slope"] / r["angle_slope"])
            out["sw_torque_at_0p1g_Nm"] = mean(tenth, lambda r: r["torque"])
            out["sw_torque_gradient_at_0p1g_Nm_per_g"] = mean(tenth, lambda r: r["torque_slope"])
            out["sw_sensitivity_at_0p1g_g_per_100deg"] = mean(tenth, lambda r: 100 / r["angle_slope"])
        if {"ay_at_0Nm_g", "sw_torque_deadband_deg"} & set(names):
            ay, hps = m.msym("ay"), m.msym("hp", self.n_hp)
            torque = self._branch(chain, self._at(hps, ay), -1.0)["torque"]
            residual = m.Function("car_ay0", [ay, hps], [torque])
            ay0 = m.rootfinder("car_ay0", residual, tol=NESTED_TOL, max_iter=NESTED_MAX_ITER)(ay0_guess, hp)
            out["ay_at_0Nm_g"] = ay0 / G  # half the loop's width: the up branch crosses at -ay0
            up0 = self._branch(chain, self._at(hp, ay0), 1.0, mirror=-1.0)
            down0 = self._branch(chain, self._at(hp, ay0), -1.0)
            out["sw_torque_deadband_deg"] = down0["angle"] - up0["angle"]
        return {k: out[k] for k in names}

    def chain_function(self, convention: str, at_end: bool):
        """(hp [m], ay guess) -> (the :attr:`symbolic` quantities, their Jacobian in hp), one Function.

        The maximum's ay is the root of dF/day = 0 near the guess (a rootfinder around the car's:
        differentiable by the implicit-function theorem); with ``at_end`` the maximum is F at the
        guess itself, which then does not move with the hardpoints.
        """
        from suspopt.model.performance import NESTED_MAX_ITER, NESTED_TOL

        hp, guess = m.msym("hp", self.n_hp), m.msym("ay0")
        if at_end:
            ay_star = guess
        else:
            ay = m.msym("ay")
            slope = self.max_condition(hp, ay)["slope_N_per_mps2"]
            slope_kn = m.Function("car_slope", [ay, hp], [slope / 1e3])
            nested = m.rootfinder("car_ay_star", slope_kn, tol=NESTED_TOL, max_iter=NESTED_MAX_ITER)
            ay_star = nested(guess, hp)
        at = self.max_condition(hp, ay_star)
        values = {"max_rack_force_N": at["rack_force_N"], "slip_at_max_deg": at["slip_deg"],
                  "ay_at_max_mps2": ay_star, **self.rates(hp)}  # fmt: skip
        factors = self.factor_functions[convention](hp)
        q = m.vertcat(factors, *[values[k] for k in self.symbolic if k not in DESIGN_FACTORS])
        return m.Function(f"car_chain_{convention}", [hp, guess], [q, m.jacobian(q, hp)])

    def forward(self, hp: np.ndarray, convention: str):
        """The forward model's rows (DESIGN_FACTORS + VEHICLE_PERFORMANCE) of the rows of hp [m]."""
        batch = evaluate_vehicle_batch(front_factors_for(self.problem), self.problem, hp, convention)
        return np.hstack([batch.factors, batch.performance]), batch


_MODELS: dict = {}


def target_model_for(problem) -> VehicleTargetModel:
    """The (cached) :class:`VehicleTargetModel` of a problem: its graph and its Functions are built
    once for the inverse design, the Pareto fronts and the tolerance analysis alike. The key holds
    the hardpoints too, since an ``ay_max = "grip"`` car's grid is the base design's own."""
    key = (problem.model_key(), tuple(sorted(problem.hardpoints_mm.items())))
    if key not in _MODELS:
        _MODELS[key] = VehicleTargetModel(problem)
    return _MODELS[key]
