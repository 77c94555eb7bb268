"""The worker side of a sweep on Dask: one task evaluates one chunk (:func:`run_chunk`).

This module is what a worker imports: it needs :mod:`suspopt.studies.sweep.chunks` and the
model, never the client's executor or its chunk store. A worker parses the problem's TOML text
once per process and keeps it (:func:`problem_from_payload`); the compiled graph is kept by
:func:`suspopt.model.engine.engine_for`.
"""

from __future__ import annotations

import os
import socket
import threading
import time

from suspopt.errors import WorkerMismatch

FAILED_TOPIC = "suspopt-failed-attempt"  # worker event: an attempt of a chunk raised

_WORKER_LOCK = threading.Lock()  # CasADi calls hold the GIL anyway; one chunk at a time per process
_PROBLEMS: dict = {}


def _worker_address() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):  # not inside a Dask worker (a direct call)
        return f"{socket.gethostname()}:{os.getpid()}"


def problem_from_payload(spec_problem):
    """The problem of a task: parsed from its TOML text once per process (cached by the text)."""
    if not isinstance(spec_problem, str):
        return spec_problem  # the frozen dataclass itself (only if its TOML did not round-trip)
    if spec_problem not in _PROBLEMS:
        import tomllib

        from suspopt.io.problem import problem_from_dict

        _PROBLEMS.clear()  # one sweep's problem at a time; a new one replaces it
        _PROBLEMS[spec_problem] = problem_from_dict(tomllib.loads(spec_problem), "<sweep client>")
    return _PROBLEMS[spec_problem]


def worker_info() -> dict:
    """What the client checks before it submits: versions, host and whether a C compiler is there."""
    import platform
    import shutil

    import numpy
    import pandas

    from suspopt._version import MODEL_VERSION, __version__
    from suspopt.core import maths as m

    return {
        "suspopt": __version__, "model_version": MODEL_VERSION, "python": platform.python_version(),
        "casadi": m.version(), "numpy": numpy.__version__, "pandas": pandas.__version__,
        "host": socket.gethostname(), "c_compiler": shutil.which(os.environ.get("CC", "gcc")) is not None,
    }  # fmt: skip


def _check_inputs(problem, wanted, address: str):
    """The input files this worker read (a .tir, by its path in the problem's TOML text) must hold
    what the client read: another file at the same path on another machine is refused."""
    if not wanted:
        return
    from suspopt.studies.sweep.store import input_record

    if input_record(problem) != wanted:
        paths = ", ".join(str(w.get("path")) for w in wanted)
        raise WorkerMismatch(
            f"worker {address} reads other contents from {paths} than the client: give every worker "
            "the same input files"
        )


def run_chunk(spec: dict, k: int, offsets):
    """Evaluate chunk ``k`` (its ``offsets`` table, indexed by config id) on this worker."""
    from suspopt._version import MODEL_VERSION, __version__
    from suspopt.model.engine import engine_for
    from suspopt.studies.sweep.chunks import evaluate_chunk

    address = _worker_address()
    mine = (__version__, MODEL_VERSION)
    theirs = (spec["suspopt_version"], spec["model_version"])
    if mine != theirs:
        raise WorkerMismatch(
            f"worker {address} runs suspopt {mine[0]} (model version {mine[1]}), the client "
            f"{theirs[0]} (model version {theirs[1]}): install the same suspopt on every worker"
        )
    try:
        with _WORKER_LOCK:
            t = time.perf_counter()
            problem = problem_from_payload(spec["problem"])
            _check_inputs(problem, spec.get("inputs"), address)
            engine = engine_for(problem, compiled=spec["compiled"])
            setup = time.perf_counter() - t
            engine.threads = spec["threads"]  # every task sets its own: not restored
            t = time.perf_counter()
            rows, curves = evaluate_chunk(engine, problem, offsets, spec["convention"])
            seconds = time.perf_counter() - t
    except Exception as exc:
        try:  # tell the client; Dask may run the task again and would not say so
            from distributed import get_worker

            reason = f"{type(exc).__name__}: {exc}"[:300]
            get_worker().log_event(FAILED_TOPIC, {"key": spec.get("key_prefix"), "chunk": k,
                                                  "worker": address, "reason": reason})  # fmt: skip
        except Exception:  # noqa: BLE001 - reporting must never hide the task's own error
            pass
        raise
    return {
        "chunk": k, "rows": rows, "curves": curves, "worker": address, "seconds": seconds,
        "setup_s": setup, "compiled": engine.compiled, "threads": engine.threads,
    }  # fmt: skip
