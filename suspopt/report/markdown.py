"""The reports' Markdown: numbers in cells, tables, and report.md with its self-contained HTML."""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

import numpy as np
import pandas as pd

from suspopt.io.files import write_text_atomic
from suspopt.statistics.regression import VIF_LIMIT

VIF_COLUMNS = ("vif", "max_vif")
VIF_ALIASED = f">{VIF_LIMIT:.0e}".replace("e+", "e")  # how an infinite (aliased) VIF is shown


def _cells(df: pd.DataFrame, digits: int) -> pd.DataFrame:
    """The table as text: floats to ``digits`` decimals (significant digits when very small or
    large), NaN empty, an infinite VIF as :data:`VIF_ALIASED`."""

    def cell(v):
        if isinstance(v, float | np.floating):
            if not np.isfinite(v):
                return "" if np.isnan(v) else str(v)
            return f"{v:.{digits}g}" if abs(v) < 1e-3 or abs(v) >= 1e5 else f"{v:.{digits}f}"
        return str(v)

    shown = df.map(cell)
    for c in VIF_COLUMNS:
        if c in df.columns:
            shown.loc[np.isinf(df[c].to_numpy(float)), c] = VIF_ALIASED
    return shown


def md_table(df: pd.DataFrame, digits: int = 4, index: bool = True) -> str:
    """A Markdown table of ``df`` (with its index as the first column unless ``index`` is false)."""
    d = _cells(df, digits)
    if index:
        d = d.reset_index()
    head = "| " + " | ".join(map(str, d.columns)) + " |"
    rule = "|" + "|".join("---" for _ in d.columns) + "|"
    rows = ["| " + " | ".join(map(str, r)) + " |" for r in d.to_numpy()]
    return "\n".join([head, rule, *rows])


class Captions:
    """Numbered captions for a report's tables and figures, in the order they are asked for.

    A caption is the paragraph directly under its table or figure and begins with ``Table N.`` or
    ``Figure N.``; the HTML styles such a paragraph as the caption of what is above it.
    """

    def __init__(self):
        self.tables = self.figures = 0

    def table(self, text: str) -> str:
        self.tables += 1
        return f"Table {self.tables}. {text}"

    def figure(self, text: str) -> str:
        self.figures += 1
        return f"Figure {self.figures}. {text}"


def write_md_html(out: Path, md: list, notes) -> None:
    """The report's lines and notes as report.md and as a self-contained report.html."""
    text = "\n".join([*md, *(line for note in notes for line in (f"Note: {note}", ""))])
    write_text_atomic(text, out / "report.md")
    write_text_atomic(_html(text, out), out / "report.html")


def _html(md: str, out: Path) -> str:
    """A self-contained HTML rendering of the report (figures inlined as base64)."""
    body, table = [], []

    def flush():
        if table:
            rows = [r for r in table if not re.match(r"^\|[-|]+\|$", r)]
            cells = [[html.escape(c.strip()) for c in r.strip("|").split("|")] for r in rows]
            h = "".join(f"<th>{c}</th>" for c in cells[0])
            b = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in cells[1:])
            body.append(f"<table><thead><tr>{h}</tr></thead><tbody>{b}</tbody></table>")
            table.clear()

    for line in md.splitlines():
        if line.startswith("|"):
            table.append(line)
            continue
        flush()
        img = re.match(r"!\[(.*)\]\((.*)\)", line)
        if img:
            data = base64.b64encode((out / img.group(2)).read_bytes()).decode()
            body.append(
                f'<figure><img alt="{html.escape(img.group(1))}" src="data:image/png;base64,{data}"></figure>'
            )
        elif line.startswith("### "):
            body.append(f"<h3>{html.escape(line[4:])}</h3>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("# "):
            body.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.strip():
            body.append(f"<p>{html.escape(line)}</p>")
    flush()
    style = (
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
        "table{border-collapse:collapse;font-size:11px;margin:1em 0}td,th{border:1px solid #ccc;padding:2px 5px;"
        "text-align:right}img{max-width:100%}"
    )
    return f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>suspopt analysis</title><style>{style}</style></head><body>{''.join(body)}</body></html>"
