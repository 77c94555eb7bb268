"""The helper process that draws a sweep's figures (suspopt.figure_process)."""

import os
import signal
import time

import numpy as np
import pytest

import suspopt.plots as plots
from suspopt.figure_process import FigureProcess, _draw
from suspopt.plots import sweep_figures

NAMES = ["rack_force_vs_ay.png", "rack_force_vs_slip.png", "castor_vs_max_rack_force.png"]


def _job(out):
    rng = np.random.default_rng(1)
    ay = np.tile(np.linspace(0.0, 8.0, 11), (20, 1))
    force = 200.0 * ay - 3.0 * ay**3 + rng.normal(0.0, 30.0, ay.shape)
    return {"out_dir": str(out), "ay": ay, "slip": ay / 2, "force": force,
            "castor_deg": rng.uniform(2.0, 4.0, 20), "max_rack_force_n": force.max(axis=1),
            "note": " (2 of 22 failed, left out)"}  # fmt: skip


def _refuse_here(monkeypatch):
    """Make drawing in this process fail, so a successful draw() proves the helper drew."""

    def refuse(**job):
        raise AssertionError("drawn in the test process, not by the helper")

    monkeypatch.setattr(plots, "sweep_figures", refuse)


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_the_helper_draws_the_same_files_as_this_process(tmp_path, monkeypatch):
    here = sweep_figures(**_job(tmp_path / "here"))
    _refuse_here(monkeypatch)
    with FigureProcess() as figures:
        pid = figures.pid
        there = figures.draw(_job(tmp_path / "there"))
    assert [p.name for p in here] == [p.name for p in there] == NAMES
    for a, b in zip(here, there, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name  # the same pixels and metadata
    assert _gone(pid)  # reaped, no orphan


def test_a_helper_that_died_is_replaced_by_drawing_here(tmp_path):
    with FigureProcess() as figures:
        os.kill(figures.pid, signal.SIGKILL)
        time.sleep(0.2)
        paths = figures.draw(_job(tmp_path))
    assert [p.name for p in paths] == NAMES and all(p.stat().st_size > 0 for p in paths)


def test_a_failure_in_the_helper_is_raised_here_with_its_own_type(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    with FigureProcess() as figures, pytest.raises(FileExistsError):
        figures.draw(_job(blocker))  # the helper fails, this process draws again and raises


def test_the_helper_ignores_ctrl_c_which_the_terminal_sends_to_the_whole_group(tmp_path, monkeypatch):
    _refuse_here(monkeypatch)
    with FigureProcess() as figures:
        time.sleep(1.0)  # past its start-up, when it has set SIGINT aside
        os.kill(figures.pid, signal.SIGINT)
        time.sleep(0.3)
        paths = figures.draw(_job(tmp_path))  # still drawn by the helper
    assert [p.name for p in paths] == NAMES


def test_a_helper_never_asked_is_stopped_on_leaving(tmp_path):
    with FigureProcess() as figures:
        pid = figures.pid
        assert pid is not None and not _gone(pid)
    assert _gone(pid)
    assert not list(tmp_path.iterdir())


def test_without_fork_the_helper_draws_everything_itself(tmp_path, monkeypatch):
    monkeypatch.delattr(os, "fork")
    paths = _draw(_job(tmp_path))
    assert [p.name for p in paths] == NAMES


def test_the_cli_sweep_draws_the_figures_the_library_draws(tmp_path, problem):
    import subprocess
    import sys
    from pathlib import Path

    from suspopt import sweep

    root = Path(__file__).resolve().parents[1]
    args = ["--design", "lhs", "--samples", "12", "--seed", "3", "--quiet"]
    command = [sys.executable, str(root / "cli.py"), "sweep", *args, "--out", str(tmp_path / "cli")]
    cli = subprocess.run(command, capture_output=True, text=True)
    assert cli.returncode == 0, cli.stderr
    assert cli.stderr == ""  # the helper says nothing either
    sweep(problem, "lhs", samples=12, seed=3, out=tmp_path / "lib")  # drawn in this process
    for name in NAMES:
        assert (tmp_path / "cli" / name).read_bytes() == (tmp_path / "lib" / name).read_bytes(), name


def test_without_an_interpreter_to_start_the_figures_are_drawn_here(tmp_path, monkeypatch):
    import sys

    monkeypatch.setattr(sys, "executable", "")
    with FigureProcess() as figures:
        assert figures.pid is None
        paths = figures.draw(_job(tmp_path))
    assert [p.name for p in paths] == NAMES
