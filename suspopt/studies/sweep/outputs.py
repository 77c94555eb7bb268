"""The outputs of a finished sweep: table, curves, problem, figures and, last, the manifest."""

from __future__ import annotations

import json
import logging
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from suspopt.figures.curves import SWEEP_FIGURE_FILES
from suspopt.io.files import tmp_path_for, write_csv_atomic, write_parquet_atomic, write_text_atomic
from suspopt.studies.sweep.chunks import centring_counts
from suspopt.studies.sweep.store import META_KEY, recorded_files

log = logging.getLogger("suspopt")

MAX_OVERLAID = 512  # curves drawn over each other in a figure; more are sampled down to this


def finish(out: Path, problem, result, plan: dict, fmt: str, n_chunks: int, t0, compiled, threads,
           interrupts, extra=None, figures=None):  # fmt: skip
    """The table, curves, problem, figures and manifest of a complete sweep (manifest last)."""
    from suspopt.io.problem import problem_to_toml

    interrupts.check()
    note = f"The problem of this sweep ({problem.source})"
    write_text_atomic(problem_to_toml(problem, note), out / "problem.toml")
    table_path = out / f"sweep.{fmt}"
    if fmt == "parquet":
        write_parquet_atomic(result.reset_index(), table_path)
    else:
        write_csv_atomic(result.reset_index(), table_path)
    interrupts.check()
    curves_path = _join_curves(out, n_chunks, fmt)
    ours = set(recorded_files(out))
    for name in ("sweep", "curves"):  # of the same sweep (its plan lists them), but one format is enough
        other = out / f"{name}.{'csv' if fmt == 'parquet' else 'parquet'}"
        if other.is_file() and other.name in ours:
            other.unlink()
        elif other.is_file():  # not written by this sweep: the user's, left as it is
            log.warning("%s: not written by this sweep, left as it is (the sweep's is %s)", other,
                        table_path.name if name == "sweep" else f"curves.{fmt}")
    interrupts.check()
    drawn = draw_figures(out, result, figures, interrupts, n_chunks)
    interrupts.check()
    manifest = {
        **plan,
        "format": fmt,
        "rows": len(result),
        "converged": int(result["converged"].sum()),
        "failed": int((~result["converged"]).sum()),
        **centring_counts(result),  # of the failed and of the converged rows
        "wall_time_s": round(time.perf_counter() - t0, 3),  # files and figures included
        "compiled": compiled,
        "threads": threads,
        "chunks": n_chunks,
        "files": [table_path.name, curves_path.name, "problem.toml", *[f.name for f in drawn]],
        "versions": versions(),
    }
    if extra is not None:  # chunks computed on Dask: what ran where, and every retry
        manifest["distributed"] = extra
    write_text_atomic(json.dumps(manifest, indent=2), out / "manifest.json")


def _join_curves(out: Path, n_chunks: int, fmt: str = "parquet") -> Path:
    """``curves.parquet`` (``curves.csv`` for ``fmt`` csv): the chunks' curves one after the
    other, without their chunk metadata. Returns its path."""
    import pyarrow.parquet as pq

    path = out / f"curves.{fmt}"
    writer = None
    curves_tmp = tmp_path_for(path)
    for k in range(n_chunks):
        part = pq.read_table(out / "chunks" / f"curves_{k:05d}.parquet")
        meta = {key: v for key, v in (part.schema.metadata or {}).items() if key != META_KEY}
        part = part.replace_schema_metadata(meta)  # the pandas part stays; the chunk's own goes
        if fmt == "csv":
            part = part.to_pandas()
            part.to_csv(curves_tmp, mode="w" if k == 0 else "a", header=k == 0, index=False)
            continue
        if writer is None:
            writer = pq.ParquetWriter(curves_tmp, part.schema)
        writer.write_table(part)
    if writer is not None:
        writer.close()
    os.replace(curves_tmp, path)
    return path


def versions() -> dict:
    """The versions of suspopt, Python and the libraries the manifest records."""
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


def _chunk_curves(out: Path, n_chunks: int, ids) -> pd.DataFrame:
    """The curves of config ids ``ids``, read from the chunk files."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = []
    for k in range(n_chunks):
        part = pq.read_table(out / "chunks" / f"curves_{k:05d}.parquet", filters=[("config_id", "in", ids)])
        parts.append(part.replace_schema_metadata({}))
    return pa.concat_tables(parts).to_pandas()


def figure_job(out: Path, result: pd.DataFrame, n_chunks: int | None = None) -> dict | None:
    """The arrays the sweep's figures are drawn from (converged configurations only, at most
    :data:`MAX_OVERLAID` of them), or None if none converged."""
    import pyarrow.parquet as pq

    ok = result.index[result["converged"].to_numpy()]
    if len(ok) == 0:
        return None
    chosen = ok
    if len(ok) > MAX_OVERLAID:
        chosen = np.sort(np.random.default_rng(0).choice(ok, MAX_OVERLAID, replace=False))
    ids = list(map(int, chosen))
    if n_chunks is None:  # a finished sweep's joined curves
        curves = pq.read_table(out / "curves.parquet", filters=[("config_id", "in", ids)]).to_pandas()
    else:  # the chunks: the same numbers whatever the format of the joined file
        curves = _chunk_curves(out, n_chunks, ids)
    notes = []
    if len(chosen) != len(ok):
        notes.append(f"{len(chosen)} of {len(ok)} shown")
    failed = len(result) - len(ok)
    if failed:
        notes.append(f"{failed} of {len(result)} failed, left out")
    whole_car = "slip_deg" not in curves  # a whole-car sweep: no common slip angle of the axle
    # one row per configuration, one column per point of its curve (a whole car's ay differ)
    curves = curves.assign(point=curves.groupby("config_id").cumcount())
    wide = {
        x: curves.pivot(index="config_id", columns="point", values=x).to_numpy()
        for x in ("ay_mps2", "rack_force_N", *(() if whole_car else ("slip_deg",)))
    }
    rows = result[result["converged"]]
    job = {
        "out_dir": str(out), "ay": wide["ay_mps2"], "slip": wide.get("slip_deg"),
        "force": wide["rack_force_N"], "castor_deg": rows["castor_deg"].to_numpy(float),
        "max_rack_force_n": rows["max_rack_force_N"].to_numpy(float) if "max_rack_force_N" in rows else None,
        "note": f" ({'; '.join(notes)})" if notes else "",
    }  # fmt: skip
    if whole_car:
        why = {1: "the axle's common slip angle is no whole-car quantity"}
        if job["max_rack_force_n"] is None:
            why[2] = "max_rack_force_N is not a column of this table"
        job["parts"] = [k for k in range(len(SWEEP_FIGURE_FILES)) if k not in why]
        for k, reason in why.items():
            log.info("a whole-car sweep: %s not drawn (%s)", SWEEP_FIGURE_FILES[k], reason)
    return job


def draw_figures(out: Path, result: pd.DataFrame, figures=None, interrupts=None, n_chunks=None):
    """The sweep's figures: drawn by ``figures`` (a started :class:`~suspopt.figures.process.
    FigureProcess`) if given, else here (a whole car's, which are fewer, always here). Returns
    their paths; none if a signal came while the helper drew (the caller's ``interrupts.check()``
    then ends the sweep)."""
    job = figure_job(out, result, n_chunks)
    if job is None:
        return []
    if figures is not None and "parts" not in job:  # the helper draws all three, its fork one of them
        signalled = None if interrupts is None else (lambda: interrupts.signum is not None)
        return figures.draw(job, cancel=signalled) or []
    from suspopt.figures.curves import sweep_figures

    return sweep_figures(**job)
