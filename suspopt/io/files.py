"""The files around a problem: reading input files, checking output directories, writing atomically.

Reading or preparing a place fails with one :class:`~suspopt.errors.ProblemError` naming the file
(or the option the place came from). Outputs are written beside their place first and then
renamed, so a reader never sees half a file.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

from suspopt.errors import ProblemError


def read_text_file(path, what: str) -> str:
    """The UTF-8 text of an input file; every way it can fail is a :class:`ProblemError`."""
    source = str(path)
    path = Path(path)
    if path.is_dir():
        raise ProblemError(f"{source}: is a folder, not a {what}")
    try:
        return path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ProblemError(f"{source}: no such file") from None
    except UnicodeDecodeError as exc:
        raise ProblemError(f"{source}: not a UTF-8 text file (byte {exc.start})") from None
    except OSError as exc:
        raise ProblemError(f"{source}: cannot be read ({exc.strerror or exc})") from None


def read_toml_file(path, what: str) -> dict:
    """The parsed TOML of an input file (problem, targets, tolerances); errors name the file."""
    try:
        return tomllib.loads(read_text_file(path, what))
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError(f"{path}: not valid TOML ({exc})") from None


def output_dir(path, key: str = "out") -> Path:
    """``path`` made a directory and shown to be writable, before any computation starts.

    A file in the way, a place that cannot be created or a directory that cannot be written is a
    :class:`ProblemError` starting with ``key`` (the keyword argument, or the command-line option).
    """
    import os
    import tempfile

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ProblemError(f"{key}: {path} is a file, not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ProblemError(f"{key}: cannot create the directory {path} ({exc.strerror or exc})") from None
    try:
        fd, probe = tempfile.mkstemp(dir=path, prefix=".suspopt-write-test-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ProblemError(f"{key}: cannot write into {path} ({exc.strerror or exc})") from None
    return path


def tmp_path_for(path: Path) -> Path:
    """Where ``path`` is written before it is renamed into place (``name.tmp`` beside it)."""
    return path.with_name(path.name + ".tmp")


def write_parquet_atomic(df, path: Path, metadata: dict[bytes, bytes] | None = None):
    """``df`` as Parquet at ``path``, without its index; ``metadata`` is added to the schema's."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    if metadata is not None:
        table = table.replace_schema_metadata({**table.schema.metadata, **metadata})
    pq.write_table(table, tmp_path_for(path))
    os.replace(tmp_path_for(path), path)


def write_csv_atomic(df, path: Path):
    """``df`` as CSV at ``path``, without its index."""
    df.to_csv(tmp_path_for(path), index=False)
    os.replace(tmp_path_for(path), path)


def write_text_atomic(text: str, path: Path):
    """``text`` at ``path``."""
    tmp_path_for(path).write_text(text)
    os.replace(tmp_path_for(path), path)
