"""A helper process that draws a sweep's figures, so that matplotlib loads while the sweep computes.

Importing and setting up matplotlib costs about as much as computing thesis512 (0.4-0.5 s on a
2-core machine), and a sweep's figures can only be drawn after its last chunk. ``suspopt sweep``
therefore starts a :class:`FigureProcess` before its own imports: the helper imports numpy and
matplotlib on the core the sweep leaves idle while it loads pandas and the graph, then waits. When
the tables are written the sweep sends it the figures' data (plain arrays, pickled through a pipe),
and it draws them with :func:`suspopt.plots.sweep_figures`, the function the sweep would otherwise
call itself, so the files are the same either way.

The helper ignores SIGINT (a terminal sends Ctrl-C to the whole process group; the sweep decides
what an interrupt means) and ends after its one job, or when its stdin closes, or when it is killed
by :meth:`FigureProcess.close`. Anything going wrong on its side -- it cannot start, it dies, it
raises -- makes :meth:`FigureProcess.draw` draw the figures in this process instead, so an error
is raised here with its real type and traceback.
"""

from __future__ import annotations

import logging
import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path

log = logging.getLogger(__name__)

# the helper finds this suspopt even when it is run from a checkout that is not installed
_SERVE = (
    f"import sys; sys.path.insert(0, {str(Path(__file__).resolve().parents[1])!r}); "
    "from suspopt.figure_process import serve; serve()"
)


class FigureProcess:
    """A started helper process that draws one sweep's figures (see the module docstring).

    Use it as a context manager, so that it is killed if the sweep never gets to its figures.
    """

    def __init__(self):
        try:
            if not sys.executable:  # an embedded interpreter that cannot start itself
                raise OSError("sys.executable is empty")
            self._proc = subprocess.Popen(
                [sys.executable, "-c", _SERVE], stdin=subprocess.PIPE, stdout=subprocess.PIPE
            )
        except OSError as exc:  # no process to be had: the figures are drawn here
            log.info("no figure process (%s): the figures will be drawn in this process", exc)
            self._proc = None
        self._done = None  # the helper that has been asked, reaped by close()

    @property
    def pid(self) -> int | None:
        """The helper's process id while it waits for its job (None without one)."""
        return None if self._proc is None else self._proc.pid

    def __enter__(self) -> FigureProcess:
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def draw(self, job: dict) -> list[Path]:
        """The paths of the figures ``sweep_figures(**job)`` draws, drawn by the helper if it can."""
        reply = self._ask(job)
        if reply is None or "paths" not in reply:
            if reply is not None:
                log.info("the figure process failed; drawing here:\n%s", reply.get("error"))
            from .plots import sweep_figures

            return sweep_figures(**job)
        return [Path(p) for p in reply["paths"]]

    def _ask(self, job: dict) -> dict | None:
        proc = self._proc
        if proc is None:
            return None
        self._proc = None  # one job per process; it exits by itself after replying
        self._done = proc
        try:
            pickle.dump(job, proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            proc.stdin.close()
            return pickle.load(proc.stdout)
        except (OSError, EOFError, pickle.UnpicklingError) as exc:  # it died or never started
            log.info("the figure process ended early (%s)", exc)
            _stop(proc)
            return None

    def close(self):
        """Stop the helper if it still runs (idempotent); a helper that has replied may still be
        exiting, and is reaped here rather than waited for in :meth:`draw`."""
        for proc in (self._proc, self._done):
            if proc is not None:
                _stop(proc)
        self._proc = self._done = None


def _stop(proc: subprocess.Popen):
    if proc.poll() is None:
        proc.kill()
    proc.wait()
    for pipe in (proc.stdin, proc.stdout):
        if pipe is not None and not pipe.closed:
            pipe.close()


def serve():
    """The helper's side: import the drawing code, warm it up, wait for one job, draw, reply.

    Where the system can fork, the job's figures are split between this process and a forked copy
    of it (the caches warm in both), since the sweep waits idle meanwhile.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    replies = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    sys.stdout = sys.stderr  # anything printed while drawing must not land in the reply pipe
    from .plots import warm_up

    warm_up()
    try:
        job = pickle.load(sys.stdin.buffer)
    except EOFError:  # the sweep ended without figures
        return
    try:
        reply = {"paths": [str(p) for p in _draw(job)]}
    except Exception as exc:  # noqa: BLE001  (sent back; the sweep draws again and raises it)
        reply = {"error": f"{type(exc).__name__}: {exc}"}
    pickle.dump(reply, replies, protocol=pickle.HIGHEST_PROTOCOL)
    replies.close()


def _draw(job: dict) -> list:
    from .plots import sweep_figures

    if not hasattr(os, "fork"):
        return sweep_figures(**job)
    read_end, write_end = os.pipe()
    pid = os.fork()  # no threads here (matplotlib starts none), so a fork is safe
    if pid == 0:  # the copy draws the slip figure and sends back its path
        code = 1
        try:
            os.close(read_end)
            os.write(write_end, str(sweep_figures(**job, parts=(1,))[0]).encode())
            code = 0
        finally:
            os._exit(code)
    os.close(write_end)
    try:
        ay, castor = sweep_figures(**job, parts=(0, 2))
    finally:  # the copy is reaped whatever happened here
        with os.fdopen(read_end, "rb") as pipe:
            slip = pipe.read().decode()
        _, status = os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0 or not slip:
        raise RuntimeError("the forked figure process could not draw the slip-angle figure")
    return [ay, Path(slip), castor]
