"""The README is the front door: its Python API block runs as printed (on a smaller sweep)."""

import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # runs the README's API block

ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_api_block_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Python API\n\n```python\n(.*?)```", text, re.S).group(1)
    # the names of the last line stand for the caller's points; a smaller sweep, into tmp
    block = block.replace(
        "suspopt.design_factors(axis_lower, axis_upper, wheel_centre, loaded_radius",
        "suspopt.design_factors((0, 0, 0), (0, 10, 100), (0, -50, 50), 289",
    )
    block = block.replace("samples=2000", "samples=64").replace('"results/lhs', f'"{tmp_path}/lhs')
    scope = {}
    exec(compile(block, "README.md", "exec"), scope)  # noqa: S102 - the README's own code
    assert scope["inv"].status == "solved"
    assert scope["result"].converged and len(scope["table"]) == 64
    assert scope["tol"].first_order["max_rack_force_N"]["sigma"] > 0
