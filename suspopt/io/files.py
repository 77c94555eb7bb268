"""Files written atomically: beside their place first, then renamed, so a reader never sees half a file."""

from __future__ import annotations

import os
from pathlib import Path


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
