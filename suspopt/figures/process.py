"""A helper process that draws a sweep's figures, so that matplotlib loads while the sweep computes.

Importing and setting up matplotlib costs about as much as computing thesis512 (0.4-0.5 s on a
2-core machine), and a sweep's figures can only be drawn after its last chunk. ``suspopt sweep``
therefore starts a :class:`FigureProcess` before its own imports: the helper imports numpy and
matplotlib on the core the sweep leaves idle while it loads pandas and the graph, then waits. When
the tables are written the sweep sends it the figures' data (plain arrays, pickled through a pipe),
and it draws them with :func:`suspopt.figures.curves.sweep_figures`, the function the sweep would otherwise
call itself, so the files are the same either way.

The helper runs in a session of its own (a terminal's Ctrl-C reaches the sweep only, which decides
what an interrupt means) and ignores SIGINT besides; on Linux it is killed when the sweep dies,
even by SIGKILL. It ends after its one job, when its stdin closes, or when
:meth:`FigureProcess.close` kills it. Anything going wrong on its side -- it cannot start, it
dies, it raises, it does not answer within ``timeout_s`` -- makes :meth:`FigureProcess.draw`
draw the figures in this process instead, so an error is raised here with its real type.
"""

from __future__ import annotations

import logging
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

log = logging.getLogger(__name__)

TIMEOUT_S = 60.0  # longest wait for the figures; a first matplotlib import builds its font cache
POLL_S = 0.05  # how often a wait for the figures looks at the caller's cancel()
PR_SET_PDEATHSIG = 1  # prctl(2): the signal a process gets when the thread that started it ends

# ``python -c`` puts the working directory first on sys.path: it is replaced by this suspopt's
# parent, so that neither a user's file there nor another installed copy is what the helper imports
_SERVE = (
    f"import sys; sys.path[0] = {str(Path(__file__).resolve().parents[1])!r}; "
    "from suspopt.figures.process import serve; serve({parent})"
)


class FigureProcess:
    """A started helper process that draws one sweep's figures (see the module docstring).

    Use it as a context manager, so that it is killed if the sweep never gets to its figures.
    """

    def __init__(self, timeout_s: float = TIMEOUT_S):
        self.timeout_s = timeout_s
        self._proc = None
        self._asked = False
        try:
            if not sys.executable:  # an embedded interpreter that cannot start itself
                raise OSError("sys.executable is empty")
            self._proc = subprocess.Popen(
                [sys.executable, "-c", _SERVE.replace("{parent}", str(os.getpid()))],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, start_new_session=os.name == "posix",
            )  # fmt: skip
        except OSError as exc:  # no process to be had: the figures are drawn here
            log.info("no figure process (%s): the figures will be drawn in this process", exc)

    @property
    def pid(self) -> int | None:
        """The helper's process id (None if it could not be started)."""
        return None if self._proc is None else self._proc.pid

    def __enter__(self) -> FigureProcess:
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def draw(self, job: dict, cancel=None) -> list[Path] | None:
        """The paths of the figures ``sweep_figures(**job)`` draws, drawn by the helper if it can.

        ``cancel``, if given, is called while waiting; once it returns true the helper is stopped
        and None is returned, with nothing drawn (a sweep that was interrupted ends at once).
        """
        reply = self._ask(job, cancel)
        if reply is _CANCELLED:
            return None
        if isinstance(reply, dict) and isinstance(reply.get("paths"), list):
            return [Path(p) for p in reply["paths"]]
        if isinstance(reply, dict):
            log.info("the figure process failed (%s); drawing here", reply.get("error"))
        from suspopt.figures.curves import sweep_figures

        return sweep_figures(**job)

    def _ask(self, job: dict, cancel):
        """The helper's reply to ``job``, None if there is none to be had, or _CANCELLED."""
        proc = self._proc
        if proc is None or self._asked:  # one job per helper
            return None
        self._asked = True
        data = pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL)
        deadline = time.monotonic() + self.timeout_s
        try:
            while True:
                try:  # the job is written and the reply read in slices of POLL_S, without deadlock
                    out, _ = proc.communicate(data, timeout=POLL_S)
                    break
                except subprocess.TimeoutExpired:
                    data = None  # communicate() goes on sending what it was given first
                    if cancel is not None and cancel():
                        self.close()
                        return _CANCELLED
                    if time.monotonic() > deadline:
                        log.warning("the figure process gave no answer in %g s: drawing here", self.timeout_s)
                        self.close()
                        return None
        except OSError as exc:  # it died before reading the job
            log.info("the figure process ended early (%s)", exc)
            self.close()
            return None
        try:
            return pickle.loads(out)
        except Exception:  # noqa: BLE001 - a helper that died mid-reply leaves any bytes at all
            return None

    def close(self):
        """Stop the helper and its fork if they still run, and reap them (idempotent)."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        if proc.poll() is None:
            try:
                if os.name == "posix":
                    os.killpg(proc.pid, signal.SIGKILL)  # its own group: the helper and its fork
                else:
                    proc.kill()
            except ProcessLookupError:
                pass
        proc.wait()
        for pipe in (proc.stdin, proc.stdout):
            if pipe is not None and not pipe.closed:
                pipe.close()


_CANCELLED = object()


def _die_with(parent: int):
    """On Linux, have the kernel kill this process when ``parent`` ends (else nothing)."""
    if sys.platform != "linux":
        return
    import ctypes

    try:
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent ended before the request took effect
        os._exit(0)


def serve(parent: int):
    """The helper's side: import the drawing code, warm it up, wait for one job, draw, reply.

    On Linux the job's figures are split between this process and a fork of it (the caches warm
    in both), since the sweep waits idle meanwhile.
    """
    _die_with(parent)
    # after _die_with: a SIGINT seen ignored (in /proc) means the death signal is set too
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # where there are no sessions (Windows)
    replies = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # whatever else is written goes to stderr
    sys.stdout = sys.stderr
    from suspopt.figures.curves import warm_up

    warm_up()
    try:
        job = pickle.load(sys.stdin.buffer)
    except EOFError:  # the sweep ended without figures
        return
    try:
        reply = {"paths": [str(p) for p in _draw(job)]}
    except Exception as exc:  # noqa: BLE001  (sent back; the sweep draws again and raises it)
        reply = {"error": f"{type(exc).__name__}: {exc}"}
    try:
        pickle.dump(reply, replies, protocol=pickle.HIGHEST_PROTOCOL)
        replies.close()
    except BrokenPipeError:  # the sweep is gone
        pass
    sys.stderr.flush()
    os._exit(0)  # nothing to tidy: the sweep's wait for the figures ends with this exit


def _draw(job: dict) -> list:
    from suspopt.figures.curves import sweep_figures

    # fork only where it is known to be safe after numpy's import: OpenBLAS's threads have fork
    # handlers on Linux, while macOS's Accelerate can hang a forked child
    if sys.platform != "linux" or not hasattr(os, "fork"):
        return sweep_figures(**job)
    read_end, write_end = os.pipe()
    helper = os.getpid()
    pid = os.fork()
    if pid == 0:  # the fork draws the slip figure and sends back its path
        code = 1
        try:
            _die_with(helper)
            os.close(read_end)
            os.write(write_end, str(sweep_figures(**job, parts=(1,))[0]).encode())
            code = 0
        finally:
            os._exit(code)
    os.close(write_end)
    try:
        ay, castor = sweep_figures(**job, parts=(0, 2))
    finally:  # the fork is reaped whatever happened here
        with os.fdopen(read_end, "rb") as pipe:
            slip = pipe.read().decode()
        _, status = os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0 or not slip:
        raise RuntimeError("the forked figure process could not draw the slip-angle figure")
    return [ay, Path(slip), castor]
