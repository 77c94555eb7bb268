"""Reading what ``suspopt sweep`` wrote: a results directory's table and its problem file."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pandas as pd

from suspopt import corners
from suspopt.errors import ProblemError

TABLES = ("sweep.parquet", "sweep.csv")  # looked for in this order
PROBLEM_FILE = "problem.toml"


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


def suspension_type(results: Path, fallback: str) -> str:
    """The suspension type named by the directory's problem.toml (a file without one is the default
    type); ``fallback`` when the directory has no problem.toml."""
    problem_file = results / PROBLEM_FILE
    if not problem_file.exists():
        return fallback
    try:
        doc = tomllib.loads(problem_file.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ProblemError(f"{problem_file}: not a readable problem file ({exc})") from None
    return str(doc.get("suspension", {}).get("type", corners.DEFAULT))


def population_labels(kinds: list[str], dirs: list[Path]) -> list[str]:
    """One distinct label per results directory: its type, with the folder's name where two
    directories share a type, numbered if that still repeats."""
    labels = [k if kinds.count(k) == 1 else f"{k} ({d.name})" for k, d in zip(kinds, dirs, strict=True)]
    if len(set(labels)) < len(labels):
        labels = [f"{lb} {i + 1}" for i, lb in enumerate(labels)]
    return labels
