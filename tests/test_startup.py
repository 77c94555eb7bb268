"""Start-up: ``import suspopt`` loads none of the heavy libraries, and every public name still works.

Deterministic checks of which modules a fresh interpreter has loaded (``sys.modules``), not timings;
benchmarks/bench_startup.py measures the time.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("statsmodels", "sklearn", "matplotlib", "matplotlib.pyplot", "scipy.optimize", "scipy.stats")


def loaded_after(code: str) -> dict:
    """Run ``code`` in a fresh interpreter; which of HEAVY it left loaded, and what it printed."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, check=True)
    *printed, modules = out.stdout.strip().splitlines()
    return {"modules": json.loads(modules), "printed": printed}


def test_import_suspopt_loads_nothing_heavy():
    got = loaded_after("import suspopt\nprint(suspopt.__file__)")
    assert got["modules"] == []
    assert Path(got["printed"][0]).resolve().is_relative_to(ROOT)  # this checkout, not an installed copy


def test_every_public_name_and_the_version_still_work():
    code = """
import suspopt
print(suspopt.__version__)
print(sorted(suspopt.__all__) == sorted(set(suspopt.__all__)))
print(all(n in dir(suspopt) for n in suspopt.__all__))
for n in suspopt.__all__:
    getattr(suspopt, n)
import suspopt.model.evaluate, suspopt.studies.optimise.inverse
print(callable(suspopt.evaluate), callable(suspopt.inverse))
from suspopt import ProblemError, evaluate, sweep
print(evaluate.__module__, sweep.__module__, issubclass(ProblemError, ValueError))
"""
    printed = loaded_after(code)["printed"]
    modules = "suspopt.model.evaluate suspopt.studies.sweep.run True"
    assert printed == ["0.1.0", "True", "True", "True True", modules]


def test_a_function_keeps_its_name_when_its_module_is_imported_first():
    # the sweep imports the module suspopt.model.evaluate before anyone asks for suspopt.evaluate
    code = "import suspopt.studies.sweep.run, suspopt.studies.optimise.inverse, suspopt\n"
    code += "print(suspopt.evaluate, suspopt.inverse)"
    printed = loaded_after(code)["printed"][0]
    assert printed.startswith("<function evaluate at ") and "<function inverse at " in printed


def test_the_old_paths_the_readme_documents_still_work():
    code = (
        "import suspopt\nfrom suspopt._version import MODEL_VERSION\n"
        "print(suspopt.version.MODEL_VERSION == MODEL_VERSION, suspopt.figure_process.FigureProcess)"
    )
    assert loaded_after(code)["printed"] == ["True <class 'suspopt.figures.process.FigureProcess'>"]


def test_unknown_names_are_attribute_errors():
    printed = loaded_after(
        "import suspopt\ntry:\n    suspopt.no_such_name\nexcept AttributeError as e:\n    print(e)"
    )["printed"]
    assert printed == ["module 'suspopt' has no attribute 'no_such_name'"]


def test_figures_do_not_use_pyplot(tmp_path):
    code = f"""
import numpy as np
from suspopt.figures.curves import sweep_figures
ay = np.tile(np.linspace(0, 8, 5), (2, 1))
paths = sweep_figures({str(tmp_path)!r}, ay, ay / 2, ay * [[100], [120]], [3.0, 3.5], [1800.0, 1900.0])
print(len(paths))
"""
    got = loaded_after(code)
    assert got["printed"] == ["3"]
    assert "matplotlib" in got["modules"] and "matplotlib.pyplot" not in got["modules"]
    for p in tmp_path.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(list(tmp_path.glob("*.png"))) == 3


def test_the_common_path_scans_no_installed_packages_for_plugins():
    """Entry points cost a scan of every installed package (about 25 ms): loading the thesis
    problem, evaluating it and making its design must find the built-in members without one."""
    code = """
import importlib.metadata as md
calls = []
real = md.entry_points
md.entry_points = lambda **k: calls.append(k) or real(**k)
import suspopt
from suspopt.studies.designs import thesis512
suspopt.evaluate(suspopt.load_problem())
suspopt.evaluate(suspopt.load_problem("problems/lotus_double_wishbone.toml"), {"wheel_centre_dx_mm": 1.0})
thesis512()
print(len(calls))
"""
    assert loaded_after(code)["printed"] == ["0"]
