"""Plug-ins: a corner type and a tyre model of another package, found through entry points.

The test writes a tiny installed package (a ``.dist-info`` with ``entry_points.txt``) into a
temporary folder and runs suspopt in a fresh interpreter with that folder on the path: the
registries must find both, a problem file must name them, and the graph must use them. The tyre
is linear and has no aligning moment, so its slip angle has a closed form that the run must meet:
both wheels at one slip angle a carry k a each, and 2 k a = m ay.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
K_N_PER_DEG = 1500.0

PLUGIN = f'''
from dataclasses import dataclass
from typing import ClassVar

from suspopt.corners.base import CornerType
from suspopt.corners.mcpherson import HARDPOINTS, THESIS_FACTORS, McPhersonCorner, mechanism_checks
from suspopt.tyres.base import TyreModel


@dataclass(frozen=True)
class LinearTyre(TyreModel):
    kind: ClassVar[str] = "proportional"  # "linear" is built in
    label: ClassVar[str] = "proportional"
    keys: ClassVar[frozenset] = frozenset({{"stiffness_N_per_deg"}})
    camber_input: ClassVar[bool] = False
    lateral_axis: ClassVar[str] = "body"

    stiffness_N_per_deg: float = {K_N_PER_DEG}

    def loads(self, fz_n, slip_deg, gamma_rad, wheel, xp=None, moment=True):
        return self.stiffness_N_per_deg * slip_deg, 0.0 * slip_deg

    def source_key(self):
        return "tyre.stiffness_N_per_deg"

    def to_toml(self):
        return ["", "[tyre]", 'model = "proportional"',
                f"stiffness_N_per_deg = {{self.stiffness_N_per_deg!r}}"]

    @classmethod
    def from_toml(cls, table, source):
        return cls(float(table.get("stiffness_N_per_deg", {K_N_PER_DEG})))


# the McPherson corner under another name: a third party's corner type needs nothing else
SPEC = CornerType(
    name="strut", label="strut corner", points=HARDPOINTS, default_factors=THESIS_FACTORS,
    corner=McPhersonCorner, checks=mechanism_checks, held="strut_length_mm", static_angles=True,
)
'''

RUN = """
import json, tomllib
from importlib import resources
import suspopt
from suspopt import corners, tyres
from suspopt.io.problem import problem_from_dict, problem_to_toml

doc = tomllib.loads(resources.files("suspopt").joinpath("data", "thesis_mcpherson.toml").read_text())
base = suspopt.evaluate(problem_from_dict(doc, "thesis.toml"))
doc["suspension"] = {"type": "strut"}
doc["tyre"] = {"model": "proportional"}
problem = problem_from_dict(doc, "plugin.toml")
again = problem_from_dict(tomllib.loads(problem_to_toml(problem)), "again.toml")
result = suspopt.evaluate(problem)
curve = result.curve
print(json.dumps({
    "corners": list(corners.names()), "tyres": list(tyres.names()),
    "label": corners.get(problem.suspension).label, "tyre": type(problem.tyre).__name__,
    "round_trip": again == problem or again.model_key() == problem.model_key(),
    "converged": bool(result.converged), "mass": problem.vehicle.front_axle_mass_kg,
    "ay": curve["ay_mps2"].tolist(), "slip": curve["slip_deg"].tolist(),
    "castor": [base.design_factors["castor_deg"], result.design_factors["castor_deg"]],
}))
"""


@pytest.fixture(scope="module")
def plugin_run(tmp_path_factory):
    site = tmp_path_factory.mktemp("site")
    (site / "tiny_plugin.py").write_text(textwrap.dedent(PLUGIN))
    info = site / "tiny_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: tiny-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[suspopt.tyres]\nproportional = tiny_plugin:LinearTyre\n\n"
        "[suspopt.corners]\nstrut = tiny_plugin:SPEC\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), str(ROOT)]))
    out = subprocess.run([sys.executable, "-c", RUN], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow  # a fresh interpreter with a plug-in package
def test_the_registries_find_the_plugins(plugin_run):
    assert plugin_run["corners"] == ["mcpherson", "double_wishbone", "strut"]
    assert plugin_run["tyres"] == ["pacejka87", "mf61", "linear", "proportional"]
    assert plugin_run["label"] == "strut corner" and plugin_run["tyre"] == "LinearTyre"
    assert plugin_run["round_trip"]


@pytest.mark.slow
def test_the_graph_runs_the_plugin_tyre_on_the_plugin_corner(plugin_run):
    assert plugin_run["converged"]
    # the same points as the thesis' McPherson: the same design factors
    assert plugin_run["castor"][1] == plugin_run["castor"][0]
    for ay, slip in zip(plugin_run["ay"], plugin_run["slip"], strict=True):
        assert slip == pytest.approx(plugin_run["mass"] * ay / (2 * K_N_PER_DEG), rel=1e-9, abs=1e-12)


def test_an_unknown_type_lists_the_known_ones():
    from suspopt import corners, loadcases, tyres
    from suspopt.errors import ProblemError

    known = r"suspension.type: 'macpherson' is not one of mcpherson, double_wishbone"
    with pytest.raises(ProblemError, match=known):
        corners.get("macpherson")
    with pytest.raises(ProblemError, match=r"suspension.type: \['x'\] is not one of mcpherson"):
        corners.get(["x"])  # a list from a TOML file: an error, not a TypeError
    with pytest.raises(ProblemError, match=r"tyre.model: 'mf52' is not one of pacejka87, mf61"):
        tyres.get("mf52")
    with pytest.raises(ProblemError, match=r"load_case.type: 'car' is not one of axle"):
        loadcases.get("car")
