"""Reading what ``suspopt sweep`` wrote: a results directory's table, its problem file and its
manifest."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pandas as pd

from suspopt import corners
from suspopt.errors import ProblemError

TABLES = ("sweep.parquet", "sweep.csv")  # looked for in this order
PROBLEM_FILE = "problem.toml"
MANIFEST_FILE = "manifest.json"


def table_path(results: Path) -> Path:
    """The sweep table of a results directory: sweep.parquet, else sweep.csv."""
    table = next((results / f for f in TABLES if (results / f).exists()), None)
    if table is None:
        raise ProblemError(f"{results}: no sweep.parquet or sweep.csv (run suspopt sweep --out {results})")
    return table


def read_table(table: Path) -> pd.DataFrame:
    """A sweep table, Parquet or CSV by its suffix; an unreadable one is a :class:`ProblemError`."""
    try:
        if table.suffix == ".parquet":
            return pd.read_parquet(table)
        return pd.read_csv(table, keep_default_na=True)
    except (OSError, ValueError, UnicodeDecodeError) as exc:  # pyarrow's errors are both
        kind = "Parquet" if table.suffix == ".parquet" else "CSV"
        raise ProblemError(f"{table}: not a readable {kind} table ({str(exc).splitlines()[0]})") from None


def _problem_doc(results: Path) -> dict | None:
    """The directory's problem.toml as a dict; None when there is none."""
    problem_file = results / PROBLEM_FILE
    if not problem_file.exists():
        return None
    try:
        return tomllib.loads(problem_file.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ProblemError(f"{problem_file}: not a readable problem file ({exc})") from None


def suspension_type(results: Path, fallback: str) -> str:
    """The suspension type named by the directory's problem.toml (a file without one is the default
    type); ``fallback`` when the directory has no problem.toml."""
    doc = _problem_doc(results)
    if doc is None:
        return fallback
    return str(doc.get("suspension", {}).get("type", corners.DEFAULT))


def sweep_summary(results: Path) -> dict:
    """What a results directory holds, for the head of a report: problem name and source file,
    suspension type, tyre, and the design (name, rows, range, seed, convention) from its manifest.

    Read from problem.toml and manifest.json without building the model; a key neither file has is
    left out (a table copied without its directory has none of them).
    """
    out: dict = {}
    doc = _problem_doc(results)
    if doc is not None:
        out["problem"] = str(doc.get("problem", {}).get("name", results.name))
        out["suspension"] = corners.get(str(doc.get("suspension", {}).get("type", corners.DEFAULT))).label
        tyre = doc.get("tyre", {})
        kind = tyre.get("model", "mf61" if "file" in tyre else "pacejka87")
        source = Path(tyre["file"]).name if "file" in tyre else "the thesis' tables"
        out["tyre"] = f"{kind} ({source})"
        if doc.get("load_case", {}).get("type") == "vehicle":  # a whole car: name its rear as well
            out["rear"] = corners.get(str(doc.get("rear", {}).get("type", corners.DEFAULT))).label
    try:
        manifest = json.loads((results / MANIFEST_FILE).read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return out
    keys = ("problem_source", "design", "samples", "levels", "range_mm", "seed", "convention", "factors")
    out.update({k: manifest[k] for k in keys if manifest.get(k) is not None})
    out.setdefault("problem", manifest.get("problem"))
    return out


def population_labels(kinds: list[str], dirs: list[Path]) -> list[str]:
    """One distinct label per results directory: its type, with the folder's name where two
    directories share a type, numbered if that still repeats."""
    labels = [k if kinds.count(k) == 1 else f"{k} ({d.name})" for k, d in zip(kinds, dirs, strict=True)]
    if len(set(labels)) < len(labels):
        labels = [f"{lb} {i + 1}" for i, lb in enumerate(labels)]
    return labels
