"""The layers of docs/architecture.md hold: import-linter's contracts in pyproject.toml are kept.

A test can fail here: the second test adds an import that runs up the layers to a copy of the
package and shows that the contract catches it.
"""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _lint(cwd: Path) -> subprocess.CompletedProcess:
    code = "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())"
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                          env={"PYTHONPATH": str(cwd), "PATH": ""})  # fmt: skip


def test_the_import_contracts_are_kept():
    out = _lint(ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "3 kept, 0 broken" in out.stdout


def test_an_import_up_the_layers_breaks_the_contract(tmp_path):
    shutil.copytree(ROOT / "suspopt", tmp_path / "suspopt", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    base = tmp_path / "suspopt" / "corners" / "base.py"
    base.write_text(base.read_text() + "\nfrom suspopt.model import engine  # noqa: E402\n")
    out = _lint(tmp_path)
    assert out.returncode != 0
    assert "suspopt.corners.base -> suspopt.model.engine" in out.stdout


def test_the_generated_part_of_the_architecture_document_is_current():
    out = subprocess.run([sys.executable, str(ROOT / "docs" / "architecture_diagram.py"), "--check"],
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr


def _graph():
    import grimp

    return grimp.build_graph("suspopt")


def test_nothing_inside_imports_the_package_face():
    """``suspopt/__init__.py`` is the lazy public API; a module importing it climbs every layer
    (import-linter sees this only through the TYPE_CHECKING block there, so it is checked here)."""
    graph = _graph()
    importers = {m for m in graph.find_modules_that_directly_import("suspopt") if m != "suspopt"}
    assert not importers, importers


def test_every_registry_lists_members_of_its_own_package():
    """The registries import their members by dotted path, which the import contract cannot see:
    each built-in member must live inside its family's package."""
    from suspopt import corners, loadcases, tyres

    for family in (corners, tyres, loadcases):
        for name, path in family.BUILTIN.items():
            module = path.partition(":")[0]
            assert module.startswith(family.__name__ + "."), (name, path)
            assert family.REGISTRY.name_of(family.get(name)) == name  # it loads, under its own name
