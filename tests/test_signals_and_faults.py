"""Issue 18, classes 1, 3 and 9: real signals to real processes, a Dask scheduler that dies, and
the progress bar on a terminal.

Every process is started by the test, given a bounded time, and killed if it overstays. A probe
(a patched function that touches a file) says when the process is where the signal must land:
inside an IPOPT iteration, inside a kinematic solve, inside the start of a local Dask cluster.
"""

import fcntl
import os
import pty
import select
import signal
import socket
import struct
import subprocess
import sys
import termios
import textwrap
import time
from pathlib import Path

import pytest

from suspopt.cli import main

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))

# runs the CLI with a probe: ``probe`` names a module attribute (a function) that touches MARKER
# each time it is called, then does what it did
WRAPPER = textwrap.dedent("""
    import importlib, sys
    marker, module, name = sys.argv[1:4]
    target = importlib.import_module(module)
    real = getattr(target, name)
    def probe(*a, **k):
        open(marker, "a").close()
        return real(*a, **k)
    setattr(target, name, probe)
    from suspopt.cli import main
    sys.exit(main(sys.argv[4:]))
""")


def _run_and_signal(tmp_path, probe: tuple, args: list, signum, after_probe_s: float = 0.0,
                    limit_s: float = 20.0, start_limit_s: float = 120.0):  # fmt: skip
    """Start the CLI, wait until the probe fires, send ``signum``; (exit code, stderr, seconds
    from the signal to the exit). The process is killed if it takes longer than ``limit_s``."""
    marker = tmp_path / f"probe_{time.monotonic_ns()}"
    cmd = [sys.executable, "-c", WRAPPER, str(marker), *probe, *args]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t = time.monotonic()
        while not marker.exists():
            assert proc.poll() is None, f"ended before the probe fired: {proc.communicate()[1][-2000:]}"
            assert time.monotonic() - t < start_limit_s, "the probe never fired"
            time.sleep(0.01)
        time.sleep(after_probe_s)
        sent = time.monotonic()
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=limit_s)
        return proc.returncode, err, time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


# ----------------------------------------------------------------------------------------------
# class 3: an interrupt stops an IPOPT solve at once (before: CasADi swallowed it, the run went on)

INVERSE = ["inverse", "--targets", "problems/targets_example.toml", "--starts", "40"]
PARETO = ["pareto", "--objectives", "max_rack_force_N:min,on_centre_rate_N_per_deg:max", "--points", "15"]


@pytest.mark.slow
@pytest.mark.parametrize(("command", "signum", "code"), [
    (INVERSE, signal.SIGINT, 130), (INVERSE, signal.SIGTERM, 143), (PARETO, signal.SIGINT, 130),
])  # fmt: skip
def test_a_signal_during_an_ipopt_solve_stops_it_at_once(tmp_path, command, signum, code):
    out = tmp_path / "out"
    rc, err, took = _run_and_signal(tmp_path, ("suspopt.studies.optimise.nlp", "interrupted"),
                                    [*command, "--out", str(out)], signum)  # fmt: skip
    assert rc == code, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.strip().splitlines()[-1] == f"interrupted ({signal.Signals(signum).name})"
    assert took < 5.0  # within the IPOPT iteration in flight (the whole run takes far longer)
    assert not any(out.glob("*.json"))  # no result of a run cut short


@pytest.mark.slow
def test_every_ctrl_c_during_kinematics_is_honoured(tmp_path):
    # before: about one in three landed inside a CasADi call and was lost (the run finished, exit 0)
    args = ["kinematics", "problems/lotus_double_wishbone.toml", "--out", str(tmp_path / "kin"),
            "--step", "0.05", "--steer", "100", "--steer-step", "0.1"]  # fmt: skip
    for delay in (0.0, 0.003, 0.011, 0.029, 0.05, 0.2):  # at different moments of the solves
        rc, err, took = _run_and_signal(tmp_path, ("suspopt.model.kinematic_sweeps", "check_interrupt"),
                                        args, signal.SIGINT, after_probe_s=delay)  # fmt: skip
        assert rc == 130, (delay, err)
        assert "Traceback" not in err and took < 5.0


# ----------------------------------------------------------------------------------------------
# class 3: local:N is bounded, and a signal during the start of the cluster is honoured


def test_local_workers_are_capped_by_the_cpus(tmp_path, capsys):
    pytest.importorskip("distributed")
    cap = 4 * (os.cpu_count() or 1)
    assert main(["sweep", "--scheduler", f"local:{cap + 1}", "--out", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"--scheduler: local:N needs N in 1..{cap} worker processes" in err
    assert not (tmp_path / "r" / "plan.json").exists()


@pytest.mark.slow
def test_sigterm_while_the_local_cluster_starts_is_exit_143(tmp_path):
    pytest.importorskip("distributed")
    args = ["sweep", "--design", "lhs", "--samples", "64", "--scheduler", "local:2", "--out",
            str(tmp_path / "r"), "--quiet"]  # fmt: skip
    for delay in (0.0, 0.5, 1.0):  # before: it waited for every worker; at 0.5 s Dask's exit hook
        # also printed a traceback over the half-started cluster
        rc, err, took = _run_and_signal(tmp_path, ("distributed", "LocalCluster"), args, signal.SIGTERM,
                                        after_probe_s=delay, limit_s=90)  # fmt: skip
        assert rc == 143, err
        assert "Traceback" not in err, err
        assert took < 30
        assert not (tmp_path / "r" / "manifest.json").exists()


# ----------------------------------------------------------------------------------------------
# class 1: a scheduler that dies mid-sweep is a failed run (exit 1), said in one line


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_a_scheduler_that_dies_mid_sweep_is_exit_1_in_one_line(tmp_path):
    pytest.importorskip("distributed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = dict(env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port",
                               str(port), "--no-dashboard"], **quiet)]  # fmt: skip
    procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nthreads", "1",
                                   "--no-nanny", "--no-dashboard"], **quiet))  # fmt: skip
    out = tmp_path / "r"
    sweep = None
    try:
        import distributed

        t = time.monotonic()
        while True:
            try:
                with distributed.Client(address, timeout=5) as client:
                    client.wait_for_workers(1, timeout=60)
                break
            except OSError:
                assert time.monotonic() - t < 60, "the test's scheduler did not start"
                time.sleep(0.2)
        cmd = [sys.executable, str(ROOT / "cli.py"), "sweep", "--design", "lhs", "--samples", "3000",
               "--chunk-size", "32", "--out", str(out), "--scheduler", address, "--quiet"]  # fmt: skip
        sweep = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        t = time.monotonic()
        while len(list((out / "chunks").glob("rows_*.parquet"))) < 2:
            assert sweep.poll() is None, sweep.communicate()[1][-2000:]
            assert time.monotonic() - t < 120
            time.sleep(0.02)
        procs[0].kill()  # the scheduler dies
        _, err = sweep.communicate(timeout=120)
    finally:
        for proc in [*procs, *([sweep] if sweep else [])]:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
    assert sweep.returncode == 1, err  # before: 2, "bad input", after pages of Dask tracebacks
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    # the error is the last line; before it there may be the client's own one-line notes of a
    # result that was lost while the scheduler went down ("chunk 2: ... it runs again")
    assert lines[-1].startswith("error: the Dask cluster at ")
    assert "chunks are finished and kept: rerun with --resume" in lines[-1]
    assert all(line.startswith("chunk ") and line.endswith("it runs again") for line in lines[:-1]), err
    kept = len(list((out / "chunks").glob("rows_*.parquet")))
    assert kept >= 2 and (out / "plan.json").exists() and not (out / "manifest.json").exists()


# ----------------------------------------------------------------------------------------------
# class 9: the progress bar on a terminal


def _on_a_terminal(args: list, columns: int) -> tuple[int, str]:
    """Run the CLI with stderr on a pseudo-terminal ``columns`` wide; (exit code, what it showed)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    env = {k: v for k, v in ENV.items() if not k.startswith("TQDM_")}
    proc = subprocess.Popen([sys.executable, "-m", "suspopt", *args], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=slave)  # fmt: skip
    os.close(slave)
    shown, t = b"", time.monotonic()
    try:
        while time.monotonic() - t < 120:
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                try:
                    data = os.read(master, 65536)
                except OSError:  # the other side closed
                    break
                if not data:
                    break
                shown += data
            elif proc.poll() is not None:
                break
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
    return proc.returncode, shown.decode(errors="replace")


@pytest.mark.slow
@pytest.mark.parametrize("columns", [100, 0])  # 0: a tty that reports no width (the case)
def test_the_sweep_shows_a_progress_bar_on_a_terminal(tmp_path, columns):
    args = ["sweep", "--design", "lhs", "--samples", "96", "--chunk-size", "32", "--out", str(tmp_path)]
    code, shown = _on_a_terminal(args, columns)
    assert code == 0, shown
    assert "sweep lhs: 100%" in shown and "96/96" in shown, repr(shown)
    code, shown = _on_a_terminal([*args, "--quiet"], columns)
    assert code == 0 and "sweep lhs" not in shown, repr(shown)


@pytest.mark.slow
def test_the_tolerance_monte_carlo_shows_a_progress_bar_on_a_terminal(tmp_path):
    args = ["tolerance", "--tolerances", "problems/tolerances_example.toml", "--monte-carlo", "300",
            "--out", str(tmp_path)]  # fmt: skip
    code, shown = _on_a_terminal(args, 100)
    assert code == 0, shown
    assert "monte carlo: 100%" in shown and "300/300" in shown, repr(shown)
    code, shown = _on_a_terminal([*args, "--quiet"], 100)
    assert code == 0 and "monte carlo" not in shown, repr(shown)


@pytest.mark.slow
def test_analyze_says_each_step_on_a_terminal(tmp_path):
    sweep = ["sweep", "--design", "lhs", "--samples", "64", "--quiet", "--out", str(tmp_path / "s")]
    assert _on_a_terminal(sweep, 100)[0] == 0
    code, shown = _on_a_terminal(["analyze", str(tmp_path / "s"), "--degree", "2"], 100)
    assert code == 0, shown
    for step in ("analyze: reading 1 sweep table ... done in", "analyze: correlations of 6 design factors",
                 "analyze: the thesis' models, degree 2, backward elimination (5/5: drop_rate_N_per_deg)",
                 "analyze: the recommended models",
                 "analyze: the figures and the report ... done in"):  # fmt: skip
        assert step in shown, repr(shown)
    code, shown = _on_a_terminal(["analyze", str(tmp_path / "s"), "--degree", "2", "--quiet"], 100)
    assert code == 0 and "analyze:" not in shown, repr(shown)
