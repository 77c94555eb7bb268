"""Forward sweeps: a design of experiments evaluated in independent chunks, streamed to disk.

A sweep is cut into chunks of configurations. Each chunk is one call of the compiled, threaded
graph and is written (atomically) as soon as it is done, so an interrupted sweep loses at most
the chunk in flight; ``resume=True`` computes only the chunks that are missing and ends with the
same table. Chunks depend on nothing but the problem and their rows, so they can be handed to any
task runner: with ``scheduler=`` they run on Dask (:mod:`suspopt.distributed`), and the client
writes them exactly as the local engine does.

Files in ``out``: ``sweep.parquet`` (or ``.csv``): one row per configuration with ``config_id``,
the offsets, the design factors, the performance, ``converged`` and ``error`` (``phase`` for
thesis512); ``curves.parquet``: rack force, slip and wheel travel over ay for every configuration,
long format, with ``converged`` per point; ``manifest.json``; ``problem.toml`` (the problem swept,
for ``suspopt analyze``); ``plan.json`` and ``chunks/`` (the resumable state); figures.

One directory, one sweep
    A sweep that starts afresh (no ``resume``, or nothing to resume) in a directory that held a
    sweep (a plan or a manifest is there) first removes that sweep's outputs: the files named
    above, the earlier manifest's files and the ``analysis/`` folder of ``suspopt analyze`` if it
    holds a report; other files stay, and so does the problem file being swept if it is the
    earlier ``problem.toml``. ``manifest.json`` is written last, so a directory with a manifest
    holds a finished sweep, and one with only ``plan.json`` and chunks an unfinished one whose
    table does not exist yet.

Resuming
    The plan (``plan.json``) records the design, the problem's fingerprint, the chunk size,
    :data:`~suspopt.version.MODEL_VERSION` and the package version; a resume with any of them
    different is refused. Each chunk file carries the hash of its plan and its chunk number in its
    Parquet metadata. A chunk is reused only if both its files read, carry this plan and number,
    have the expected columns and types, hold the chunk's config ids in order and the design's
    offsets to the last bit; any other chunk is computed again, with a warning naming it.

Interrupts
    While a sweep runs, SIGINT and SIGTERM only take note (the signal must not land inside a
    CasADi call, where it turns into a SWIG error or is lost). The chunk in flight is finished and
    written, then :class:`SweepInterrupted` (a ``KeyboardInterrupt``) is raised; the previous
    handlers are back in place by then. The CLI exits with 128 + the signal's number: 130 for
    SIGINT (Ctrl-C), 143 for SIGTERM. Signals are only deferred in the main thread (Python
    delivers them nowhere else).

Figures leave failed configurations out and say how many in their title.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import platform
import shutil
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd

from suspopt._version import MODEL_VERSION
from suspopt.core.geometry import CONVENTIONS, DESIGN_FACTORS
from suspopt.corners.hardpoints import check_offsets_fit, default_factors
from suspopt.errors import ProblemError, check_int
from suspopt.figures.curves import SWEEP_FIGURE_FILES
from suspopt.io.problem import output_dir
from suspopt.model.engine import engine_for
from suspopt.model.performance import PERFORMANCE
from suspopt.studies.designs import factor_names, make_design
from suspopt.studies.sweep.chunks import CURVE_KEEP, evaluate_chunk

log = logging.getLogger("suspopt")
CHUNK_SIZE = 256
MAX_OVERLAID = 512
MAX_WORKERS = 64  # threads a sweep may ask of the mapped graph (a typo guard, not a tuning)
META_KEY = b"suspopt"  # Parquet schema metadata of a chunk file: its plan and number
OUTPUTS = (
    "manifest.json",
    "sweep.parquet",
    "sweep.csv",
    "curves.parquet",
    "problem.toml",
    *SWEEP_FIGURE_FILES,
)
INTERRUPTING = (signal.SIGINT, signal.SIGTERM)


class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by a signal, after its last chunk was written; ``signum`` names the signal."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"sweep interrupted by {signal.Signals(signum).name}")


class DeferredInterrupts:
    """Context in which SIGINT and SIGTERM are noted instead of acted on; :meth:`check` acts.

    Leaving the context restores the previous handlers and raises :class:`SweepInterrupted` if a
    signal arrived since the last check. Outside the main thread it does nothing (signals reach
    only the main thread). Nested use is fine: the inner context hands the outer one's handlers
    back on exit.
    """

    def __init__(self):
        self.signum: int | None = None
        self._previous: dict = {}

    def _note(self, signum, frame):
        if self.signum is None:
            self.signum = signum

    def __enter__(self) -> DeferredInterrupts:
        if threading.current_thread() is threading.main_thread():
            for s in INTERRUPTING:
                if signal.getsignal(s) is not signal.SIG_IGN:  # an ignored signal stays ignored
                    self._previous[s] = signal.signal(s, self._note)
        return self

    def __exit__(self, exc_type, exc, tb):
        for s, handler in self._previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)  # None: set outside Python
        self._previous = {}
        if exc_type is None:
            self.check()  # a signal after the last check is not lost
        return False

    def check(self):
        """Raise :class:`SweepInterrupted` if a signal arrived."""
        if self.signum is not None:
            raise SweepInterrupted(self.signum)


def _problem_fingerprint(problem) -> str:
    parts = (sorted(problem.hardpoints_mm.items()), problem.model_key())
    return hashlib.sha256(repr(parts).encode()).hexdigest()[:16]


def _plan_hash(plan: dict) -> str:
    return hashlib.sha256(json.dumps(plan, sort_keys=True).encode()).hexdigest()[:16]


def _factors_for(problem, factors) -> tuple:
    """The factors asked for, or the suspension type's default study factors; all of its type."""
    names = factor_names(factors, default_factors(problem.suspension))
    check_offsets_fit(names, problem.suspension, "factors")
    return names


def _tmp(path: Path) -> Path:
    return path.with_name(path.name + ".tmp")


def _write_atomic(df: pd.DataFrame, path: Path, meta: dict | None = None):
    """``df`` as Parquet at ``path``: written beside it, then renamed (never a half file)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    if meta is not None:
        table = table.replace_schema_metadata({**table.schema.metadata, META_KEY: json.dumps(meta).encode()})
    pq.write_table(table, _tmp(path))
    os.replace(_tmp(path), path)


def _write_text_atomic(text: str, path: Path):
    _tmp(path).write_text(text)
    os.replace(_tmp(path), path)


def _versions() -> dict:
    import importlib
    from importlib.metadata import PackageNotFoundError, version

    from suspopt._version import __version__

    def of(name):  # a module's own version if it is loaded, else its installed one (no import)
        module = sys.modules.get(name)
        if module is None:
            try:
                return version(name)
            except PackageNotFoundError:  # installed without metadata: ask the module itself
                module = importlib.import_module(name)
        return module.__version__

    return {
        "suspopt": __version__, "python": platform.python_version(), "casadi": of("casadi"),
        "numpy": np.__version__, "pandas": pd.__version__, "scipy": of("scipy"),
        "matplotlib": of("matplotlib"),
    }  # fmt: skip


def _check_settings(convention, fmt, chunk_size, workers):
    if convention not in CONVENTIONS:
        raise ProblemError(f"convention: {convention!r} is not one of {', '.join(CONVENTIONS)}")
    if fmt not in ("parquet", "csv"):
        raise ProblemError(f"fmt: {fmt!r} is not one of parquet, csv")
    check_int("chunk_size", chunk_size, 1)
    if workers is not None:
        check_int("workers", workers, 1, MAX_WORKERS)


def _read_plan(plan_path: Path) -> dict:
    try:
        old = json.loads(plan_path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else "not valid JSON"
        raise ProblemError(
            f"{plan_path}: not a readable sweep plan ({reason}); rerun without --resume to start "
            "the sweep again"
        ) from None
    if not isinstance(old, dict):
        raise ProblemError(
            f"{plan_path}: not a sweep plan (a JSON object is expected); rerun without --resume "
            "to start the sweep again"
        )
    return old


def _clear_outputs(out: Path, keep: Path | None = None):
    """Remove the outputs of an earlier sweep in ``out``: only names a sweep writes, only if one
    did (a plan or a manifest is there), and never ``keep`` (the problem file being swept)."""
    if not ((out / "plan.json").exists() or (out / "manifest.json").exists()):
        return
    listed = []
    try:
        listed = json.loads((out / "manifest.json").read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        pass
    keep = keep.resolve() if keep is not None else None
    removed = []
    # the manifest first: from then on the directory no longer claims a finished sweep
    for name in (*OUTPUTS, *[f for f in listed if isinstance(f, str) and "/" not in f and f[:1] != "."]):
        for path in (out / name, _tmp(out / name)):
            if (path.is_file() or path.is_symlink()) and path.resolve() != keep:
                path.unlink()
                removed.append(path.name)
    if (out / "chunks").is_dir():
        shutil.rmtree(out / "chunks", ignore_errors=True)
        removed.append("chunks/")
    report = out / "analysis"
    if (report / "report.html").exists() or (report / "report.md").exists():
        shutil.rmtree(report, ignore_errors=True)
        removed.append("analysis/")
    for path in (out / "plan.json", _tmp(out / "plan.json")):
        if path.exists():
            path.unlink()
    log.info("%s: removed the earlier sweep's %s", out, ", ".join(removed) or "plan")


def sweep(
    problem,
    design: str = "thesis512",
    *,
    factors=None,
    levels: int = 3,
    samples: int = 512,
    range_mm: float | None = None,
    seed: int = 0,
    convention: str = "iso",
    workers: int | None = None,
    out=None,
    fmt: str = "parquet",
    resume: bool = False,
    progress: bool = False,
    chunk_size: int = CHUNK_SIZE,
    compiled: bool = True,
    scheduler=None,
    figures=None,
) -> pd.DataFrame:
    """Evaluate a design of experiments; returns one row per configuration.

    Parameters
    ----------
    design : {"thesis512", "factorial", "lhs", "sobol"}
        See :mod:`suspopt.designs`; ``levels`` (factorial), ``samples`` and ``seed`` (lhs, sobol),
        ``range_mm`` (half-width of the offsets, default 10 mm) and ``factors`` (offset names,
        default the thesis' eight) set it up.
    out : path, optional
        Directory for the chunks, the tables, the manifest and the figures; without it nothing is
        written. Outputs of an earlier sweep there are removed unless this one resumes it.
    resume : bool
        Keep the valid chunks already in ``out`` (they must be of the same plan) and compute the
        rest.
    workers : int, optional
        Threads of the mapped graph: per sweep here, per chunk on a Dask worker (default 1 there).
    scheduler : str or distributed.Client, optional
        Run the chunks on Dask (:mod:`suspopt.distributed`): ``"local:N"`` starts N worker
        processes on this machine for this sweep, ``"tcp://host:8786"`` uses a running scheduler,
        a ``distributed.Client`` is used as it is. Plan, chunks and tables are the same as without
        it; the manifest adds a ``distributed`` section. Without it Dask is not imported.
    figures : suspopt.figures.process.FigureProcess, optional
        A started helper process to draw the figures in (the CLI starts one before its own imports,
        so that matplotlib loads while the sweep computes); by default they are drawn here.

    Raises
    ------
    ProblemError
        A bad argument; the message starts with the keyword's name (``"levels: ..."``). With a
        scheduler also: it cannot be reached, has no workers, or a worker lacks this suspopt.
    SweepInterrupted
        SIGINT or SIGTERM arrived; every finished chunk is on disk (see the module docstring).
    """
    t0 = time.perf_counter()
    _check_settings(convention, fmt, chunk_size, workers)
    factors = _factors_for(problem, factors)
    table = make_design(design, factors, range_mm=range_mm, levels=levels, samples=samples, seed=seed)
    table.index = pd.RangeIndex(len(table), name="config_id")
    n_chunks = (len(table) + chunk_size - 1) // chunk_size
    from suspopt._version import __version__

    plan = {
        "problem": problem.name, "problem_source": problem.source,
        "problem_fingerprint": _problem_fingerprint(problem), "design": design,
        "factors": [c for c in table.columns if c != "phase"], "levels": levels,
        "samples": samples, "range_mm": float(range_mm) if range_mm is not None else 10.0,
        "seed": seed, "convention": convention, "chunk_size": chunk_size, "rows": len(table),
        "model_version": MODEL_VERSION, "suspopt_version": __version__,
    }  # fmt: skip
    out = Path(out) if out is not None else None
    if out is not None:
        output_dir(out, "out")
    with DeferredInterrupts() as interrupts, contextlib.ExitStack() as cluster:
        if scheduler is not None:  # connected first: a scheduler that fails leaves ``out`` as it was
            connection = _connect(cluster, scheduler, interrupts)
        chunk_dir = None
        if out is not None:
            chunk_dir = out / "chunks"
            plan_path = out / "plan.json"
            if resume and plan_path.exists():
                old = _read_plan(plan_path)
                if old != plan:
                    diff = sorted(k for k in {*plan, *old} if old.get(k) != plan.get(k))
                    raise ProblemError(
                        f"{out}: holds a different sweep (differs in {', '.join(diff)}); "
                        "rerun without --resume or choose another --out"
                    )
            else:
                if resume:
                    log.info("%s: no plan.json, nothing to resume: starting the sweep", out)
                source = Path(problem.source) if not problem.source.startswith("<") else None
                _clear_outputs(out, keep=source)
            chunk_dir.mkdir(parents=True, exist_ok=True)
            _write_text_atomic(json.dumps(plan, indent=2), plan_path)
        interrupts.check()
        if scheduler is not None:
            run = _ChunkRun(None, problem, table, chunk_dir, chunk_size, convention, _plan_hash(plan))
            result, extra = _run_on_cluster(run, connection, progress, design, interrupts, compiled, workers)
            cluster.close()  # local:N workers stop before the tables and figures are written
            if out is not None:
                threads, all_compiled = extra["threads_per_chunk"], extra.pop("compiled")
                _finish(out, problem, result, plan, fmt, n_chunks, t0, all_compiled, threads, interrupts,
                        extra, figures)  # fmt: skip
            return result

        engine = engine_for(problem, compiled=compiled)
        threads_before = engine.threads
        engine.threads = workers or threads_before  # the engine is shared: restored below
        try:
            interrupts.check()
            run = _ChunkRun(engine, problem, table, chunk_dir, chunk_size, convention, _plan_hash(plan))
            result = run.all(progress, design, interrupts)
            if out is not None:
                _finish(out, problem, result, plan, fmt, n_chunks, t0, engine.compiled, engine.threads,
                        interrupts, figures=figures)  # fmt: skip
        finally:
            engine.threads = threads_before
    return result  # leaving the context raised SweepInterrupted if a signal came after all


class _NoBar:
    """A progress bar nobody sees, without importing tqdm for it."""

    def update(self, n: int = 1):
        pass

    def set_postfix_str(self, text: str = "", refresh: bool = True):
        pass

    def close(self):
        pass


class _ChunkRun:
    """The chunks of one sweep: which are on disk and valid, computing and writing the others."""

    def __init__(self, engine, problem, table, chunk_dir, chunk_size, convention, plan_hash):
        self.engine, self.problem, self.table = engine, problem, table
        self.chunk_dir, self.chunk_size, self.convention = chunk_dir, chunk_size, convention
        self.plan_hash = plan_hash
        self.n_chunks = (len(table) + chunk_size - 1) // chunk_size

    def part(self, k: int) -> pd.DataFrame:
        return self.table.iloc[k * self.chunk_size : (k + 1) * self.chunk_size]

    def paths(self, k: int):
        return self.chunk_dir / f"rows_{k:05d}.parquet", self.chunk_dir / f"curves_{k:05d}.parquet"

    def meta(self, k: int) -> dict:
        from suspopt._version import __version__

        return {"plan": self.plan_hash, "chunk": k, "model_version": MODEL_VERSION, "suspopt": __version__}

    def expected_schemas(self):
        offsets = [(c, "int64" if c == "phase" else "double") for c in self.table.columns]
        rows = [("config_id", "int64"), *offsets, *[(c, "double") for c in (*DESIGN_FACTORS, *PERFORMANCE)],
                ("converged", "bool"), ("error", "string")]  # fmt: skip
        curves = [("config_id", "int64"), *[(c, "double") for c in CURVE_KEEP], ("converged", "bool")]
        return rows, curves

    def mismatch(self, k: int, rows_schema, curves_schema, rows: pd.DataFrame, curve_ids) -> str | None:
        """Why a chunk's content is not chunk ``k`` of this plan, or None.

        The one check of a chunk's columns and types (Arrow schemas), config ids, offsets and
        curve points, whether it was read back from disk (:meth:`load`) or returned by a Dask
        worker (:mod:`suspopt.distributed`). ``rows`` holds ``config_id`` as a column.
        """
        given = (rows_schema, "rows"), (curves_schema, "curves")
        for (schema, what), want in zip(given, self.expected_schemas(), strict=True):
            # pandas writes text as string or large_string depending on its version: one type here
            got = [(f.name, str(f.type).removeprefix("large_")) for f in schema]
            if got != want:
                return f"its {what} do not have the expected columns and types"
        part = self.part(k)
        ids = part.index.to_numpy()
        if len(rows) != len(part) or not np.array_equal(rows["config_id"].to_numpy(), ids):
            return f"it does not hold config ids {ids[0]}..{ids[-1]}"
        if not np.array_equal(rows[list(part.columns)].to_numpy(), part.to_numpy()):
            return "its offsets differ from the plan's design"
        n_ay = len(self.problem.ay_grid_mps2)
        if not np.array_equal(curve_ids, np.repeat(ids, n_ay)):
            return f"its curves do not hold {n_ay} points of each of config ids {ids[0]}..{ids[-1]}"
        return None

    def load(self, k: int):
        """The rows of chunk ``k`` from disk, or None (with a warning if a file was there)."""
        rows_path, curves_path = self.paths(k)
        if not rows_path.exists():
            return None
        reason = self._invalid(k, rows_path, curves_path)
        if isinstance(reason, pd.DataFrame):
            return reason
        log.warning("%s: %s; computing chunk %d again", rows_path, reason, k)
        return None

    def _invalid(self, k, rows_path, curves_path):
        """The chunk's rows if it belongs to this sweep, else the reason why not."""
        import pyarrow.parquet as pq

        if not curves_path.exists():
            return f"its curves file {curves_path.name} is missing"
        try:  # of the curves (n_ay rows per configuration) only the schema and the ids are read
            rows_t = pq.read_table(rows_path)
            curves_schema = pq.read_schema(curves_path)
            curve_ids = pq.read_table(curves_path, columns=["config_id"]).column("config_id").to_numpy()
        except Exception as exc:  # noqa: BLE001 - a damaged file may fail in many ways
            return f"unreadable ({type(exc).__name__}: {str(exc)[:80]})"
        for schema, what in ((rows_t.schema, "rows"), (curves_schema, "curves")):
            try:
                meta = json.loads((schema.metadata or {}).get(META_KEY, b"null"))
            except ValueError:
                meta = None
            if meta != self.meta(k):
                if not isinstance(meta, dict):
                    return f"its {what} file carries no sweep metadata"
                diff = sorted(key for key in self.meta(k) if meta.get(key) != self.meta(k)[key])
                return f"its {what} file was written by another sweep or model (differs in {', '.join(diff)})"
        rows = rows_t.to_pandas()
        reason = self.mismatch(k, rows_t.schema, curves_schema, rows, curve_ids)
        if reason is not None:
            return reason
        return rows.set_index("config_id")

    def compute(self, k: int) -> pd.DataFrame:
        rows, curves = evaluate_chunk(self.engine, self.problem, self.part(k), self.convention)
        self.write(k, rows, curves)
        return rows

    def write(self, k: int, rows: pd.DataFrame, curves: pd.DataFrame):
        """Chunk ``k``'s files (if the sweep has a directory), whatever computed them."""
        if self.chunk_dir:
            rows_path, curves_path = self.paths(k)
            # curves first: a rows file is the mark of a finished chunk
            _write_atomic(curves, curves_path, self.meta(k))
            _write_atomic(rows.reset_index(), rows_path, self.meta(k))

    def start(self, progress: bool, design: str):
        """The chunks already on disk (None where missing) and a progress bar counting them."""
        parts = [self.load(k) if self.chunk_dir else None for k in range(self.n_chunks)]
        if not (progress and sys.stderr.isatty()):
            return parts, _NoBar()
        from tqdm import tqdm

        bar = tqdm(
            total=len(self.table), initial=sum(len(p) for p in parts if p is not None), unit="config",
            file=sys.stderr, desc=f"sweep {design}",
        )  # fmt: skip
        return parts, bar

    def all(self, progress: bool, design: str, interrupts: DeferredInterrupts) -> pd.DataFrame:
        """Every chunk, loaded or computed, in order."""
        parts, bar = self.start(progress, design)
        try:
            for k in range(self.n_chunks):
                if parts[k] is None:
                    interrupts.check()
                    parts[k] = self.compute(k)
                    bar.update(len(parts[k]))
        finally:
            bar.close()
        return pd.concat(parts)


def _connect(stack: contextlib.ExitStack, scheduler, interrupts):
    """A Dask client (closed with ``stack``), its label, the workers' info and the time it took."""
    from suspopt.studies.sweep import dask as dist

    t = time.perf_counter()
    client, label = stack.enter_context(dist.connect(scheduler))
    interrupts.check()
    infos = dist.check_workers(client, label)
    interrupts.check()
    return client, label, infos, time.perf_counter() - t


def _run_on_cluster(run: _ChunkRun, connection, progress, design, interrupts, compiled, workers):
    """Every chunk, loaded or computed on Dask, in order; and the manifest's ``distributed`` part."""
    from suspopt.studies.sweep import dask as dist

    client, label, infos, startup = connection
    parts, bar = run.start(progress, design)
    loaded = sum(p is not None for p in parts)
    try:
        cluster = dist.ClusterRun(client, label, run, parts, convention=run.convention,
                                  compiled=compiled, threads=workers)  # fmt: skip
        cluster.all(bar, interrupts)
        extra = cluster.summary(loaded, startup, infos)
    finally:
        bar.close()
    per_worker = extra["per_worker"].values()
    # the graph ran compiled only if it did on every worker that computed a chunk (and on none
    # if all chunks came from disk: then the flag says what was asked for)
    extra["compiled"] = all(w["compiled"] for w in per_worker) if per_worker else compiled
    return pd.concat(parts), extra


def _finish(out: Path, problem, result, plan: dict, fmt: str, n_chunks: int, t0, compiled, threads,
            interrupts, extra=None, figures=None):  # fmt: skip
    """The table, curves, problem, figures and manifest of a complete sweep (manifest last)."""
    import pyarrow.parquet as pq

    from suspopt.io.problem import problem_to_toml

    interrupts.check()
    note = f"The problem of this sweep ({problem.source})"
    _write_text_atomic(problem_to_toml(problem, note), out / "problem.toml")
    table_path = out / f"sweep.{fmt}"
    if fmt == "parquet":
        _write_atomic(result.reset_index(), table_path)
    else:
        result.reset_index().to_csv(_tmp(table_path), index=False)
        os.replace(_tmp(table_path), table_path)
    other = out / f"sweep.{'csv' if fmt == 'parquet' else 'parquet'}"
    if other.exists():  # of the same sweep (the plan matched), but one table is enough
        other.unlink()
    interrupts.check()
    writer = None
    curves_tmp = _tmp(out / "curves.parquet")
    for k in range(n_chunks):
        part = pq.read_table(out / "chunks" / f"curves_{k:05d}.parquet")
        meta = {key: v for key, v in (part.schema.metadata or {}).items() if key != META_KEY}
        part = part.replace_schema_metadata(meta)  # the pandas part stays; the chunk's own goes
        if writer is None:
            writer = pq.ParquetWriter(curves_tmp, part.schema)
        writer.write_table(part)
    writer.close()
    os.replace(curves_tmp, out / "curves.parquet")
    interrupts.check()
    drawn = _figures(out, result, figures, interrupts)
    interrupts.check()
    manifest = {
        **plan,
        "format": fmt,
        "rows": len(result),
        "converged": int(result["converged"].sum()),
        "failed": int((~result["converged"]).sum()),
        "wall_time_s": round(time.perf_counter() - t0, 3),  # files and figures included
        "compiled": compiled,
        "threads": threads,
        "chunks": n_chunks,
        "files": [table_path.name, "curves.parquet", "problem.toml", *[f.name for f in drawn]],
        "versions": _versions(),
    }
    if extra is not None:  # chunks computed on Dask: what ran where, and every retry
        manifest["distributed"] = extra
    _write_text_atomic(json.dumps(manifest, indent=2), out / "manifest.json")


def _figures(out: Path, result: pd.DataFrame, figures=None, interrupts=None):
    """The sweep's figures: drawn by ``figures`` (a started :class:`~suspopt.figures.process.
    FigureProcess`) if given, else here. Returns their paths; none if a signal came while the
    helper drew (the caller's ``interrupts.check()`` then ends the sweep)."""
    import pyarrow.parquet as pq

    ok = result.index[result["converged"].to_numpy()]
    if len(ok) == 0:
        return []
    chosen = ok
    if len(ok) > MAX_OVERLAID:
        chosen = np.sort(np.random.default_rng(0).choice(ok, MAX_OVERLAID, replace=False))
    curves = pq.read_table(out / "curves.parquet", filters=[("config_id", "in", list(map(int, chosen)))])
    curves = curves.to_pandas()
    notes = []
    if len(chosen) != len(ok):
        notes.append(f"{len(chosen)} of {len(ok)} shown")
    failed = len(result) - len(ok)
    if failed:
        notes.append(f"{failed} of {len(result)} failed, left out")
    wide = {  # one row per configuration, one column per ay point
        x: curves.pivot(index="config_id", columns="ay_mps2", values=x).to_numpy()
        for x in ("ay_mps2", "slip_deg", "rack_force_N")
    }
    rows = result[result["converged"]]
    job = {
        "out_dir": str(out), "ay": wide["ay_mps2"], "slip": wide["slip_deg"],
        "force": wide["rack_force_N"], "castor_deg": rows["castor_deg"].to_numpy(float),
        "max_rack_force_n": rows["max_rack_force_N"].to_numpy(float),
        "note": f" ({'; '.join(notes)})" if notes else "",
    }  # fmt: skip
    if figures is not None:
        signalled = None if interrupts is None else (lambda: interrupts.signum is not None)
        return figures.draw(job, cancel=signalled) or []
    from suspopt.figures.curves import sweep_figures

    return sweep_figures(**job)
