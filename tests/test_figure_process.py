"""The helper process that draws a sweep's figures (suspopt.figure_process)."""

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

import suspopt.figures.curves as plots
from suspopt.figures.curves import sweep_figures
from suspopt.figures.process import FigureProcess, _draw

pytestmark = pytest.mark.slow  # helper processes and CLI sweeps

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


def test_a_failure_in_the_helper_is_raised_here_with_its_own_type(tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    here = []
    real = plots.sweep_figures
    monkeypatch.setattr(plots, "sweep_figures", lambda **job: here.append(1) or real(**job))
    with FigureProcess() as figures, pytest.raises(FileExistsError):
        figures.draw(_job(blocker))  # the helper fails, this process draws again and raises
    assert here == [1]


def _ignores_sigint(pid: int) -> bool:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigIgn:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGINT - 1) & 1)
    return False


linux = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc")


@linux
def test_the_helper_is_out_of_reach_of_ctrl_c(tmp_path, monkeypatch):
    _refuse_here(monkeypatch)
    with FigureProcess() as figures:
        # a terminal's Ctrl-C goes to the foreground group: the helper is in a session of its own
        assert os.getpgid(figures.pid) != os.getpgid(0)
        deadline = time.monotonic() + 30
        while not _ignores_sigint(figures.pid) and time.monotonic() < deadline:
            time.sleep(0.01)
        os.kill(figures.pid, signal.SIGINT)  # and a SIGINT sent to it anyway is ignored
        paths = figures.draw(_job(tmp_path))  # still drawn by the helper
    assert [p.name for p in paths] == NAMES


def test_a_helper_never_asked_is_stopped_on_leaving():
    with FigureProcess() as figures:
        pid = figures.pid
        assert pid is not None and not _gone(pid)
    assert _gone(pid)


def test_a_helper_that_does_not_answer_is_stopped_and_the_figures_drawn_here(tmp_path):
    with FigureProcess(timeout_s=1.0) as figures:
        pid = figures.pid
        os.kill(pid, signal.SIGSTOP)  # hung
        t = time.monotonic()
        paths = figures.draw(_job(tmp_path))
        waited = time.monotonic() - t
        assert _gone(pid)
    assert [p.name for p in paths] == NAMES and all(p.stat().st_size > 0 for p in paths)
    assert 1.0 <= waited < 30


def test_a_signal_while_waiting_stops_the_helper_and_draws_nothing(tmp_path):
    with FigureProcess() as figures:
        pid = figures.pid
        os.kill(pid, signal.SIGSTOP)
        t = time.monotonic()
        assert figures.draw(_job(tmp_path), cancel=lambda: time.monotonic() - t > 0.2) is None
        assert time.monotonic() - t < 10 and _gone(pid)
    assert not list(tmp_path.glob("*.png"))


@linux
def test_the_helper_dies_with_a_killed_sweep():
    import subprocess
    import sys

    code = "from suspopt.figures.process import FigureProcess\n"
    code += "f = FigureProcess()\nprint(f.pid, flush=True)\n"
    code += "import time\ntime.sleep(60)"
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    helper = int(parent.stdout.readline())
    deadline = time.monotonic() + 30
    while not _ignores_sigint(helper) and time.monotonic() < deadline:  # its death signal is set
        time.sleep(0.01)
    os.kill(helper, signal.SIGSTOP)  # so that it cannot end by itself when its stdin closes
    parent.kill()  # SIGKILL: no Python code of the parent runs
    parent.wait()
    deadline = time.monotonic() + 10
    while not _gone(helper) and time.monotonic() < deadline:
        time.sleep(0.02)
    gone = _gone(helper)
    if not gone:  # the test failed: do not leave it behind
        os.kill(helper, signal.SIGKILL)
    assert gone


def test_without_fork_the_helper_draws_everything_itself(tmp_path, monkeypatch):
    monkeypatch.delattr(os, "fork")
    paths = _draw(_job(tmp_path))
    assert [p.name for p in paths] == NAMES


def test_the_cli_sweep_draws_the_figures_the_library_draws(tmp_path, problem):
    import json
    import subprocess
    import sys

    from suspopt import sweep

    # the command as `suspopt sweep` runs it, reporting whether it imported matplotlib itself
    argv = ["sweep", "--design", "lhs", "--samples", "12", "--seed", "3", "--quiet"]
    argv += ["--out", str(tmp_path / "cli")]
    code = f"import sys\nfrom suspopt.cli import main\nprint(main({argv!r}), 'matplotlib' in sys.modules)"
    cli = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert cli.stdout.split() == ["0", "False"], cli.stderr  # drawn by the helper, not here
    assert cli.stderr == ""  # the helper says nothing either
    manifest = json.loads((tmp_path / "cli" / "manifest.json").read_text())
    assert manifest["files"][-3:] == NAMES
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
