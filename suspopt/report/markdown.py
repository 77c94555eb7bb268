"""The reports' Markdown: numbers in cells, tables, and report.md with its self-contained HTML."""

from __future__ import annotations

import base64
import html
import mimetypes
import re
from pathlib import Path

import numpy as np
import pandas as pd
from markdown_it import MarkdownIt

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


MD_MARKS = re.compile(r"([\\*`|])")  # read as emphasis, code or a cell border inside a table


def _literal(cell) -> str:
    """A cell's text with the Markdown marks escaped: a term ``a*b*c`` stays a product, not emphasis."""
    return MD_MARKS.sub(r"\\\1", str(cell))


def md_table(df: pd.DataFrame, digits: int = 4, index: bool = True) -> str:
    """A Markdown table of ``df`` (with its index as the first column unless ``index`` is false)."""
    d = _cells(df, digits)
    if index:  # an unnamed index gets an empty header, not pandas' "index"
        d = d.reset_index(names=[df.index.name or ""])
    head = "| " + " | ".join(map(_literal, d.columns)) + " |"
    rule = "|" + "|".join("---" for _ in d.columns) + "|"
    rows = ["| " + " | ".join(map(_literal, r)) + " |" for r in d.to_numpy()]
    return "\n".join([head, rule, *rows])


class Captions:
    """Numbered captions for a report's tables and figures, in the order they are asked for.

    A caption is the paragraph directly under its table or figure (after a blank line: a line right
    under a table would be read as one more row) and begins with ``Table N.`` or ``Figure N.``; the
    HTML makes it the figure's ``<figcaption>`` or styles it as the caption of the table above it.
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
    write_text_atomic(md_html(text, out), out / "report.html")


CAPTION = re.compile(r"(Table|Figure) \d+\.")
STYLE = """
body{font-family:system-ui,sans-serif;line-height:1.45;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}
h1,h2,h3{line-height:1.2}
code{font-size:.92em;background:#f3f3f3;padding:0 .2em;border-radius:3px}
.table-scroll{overflow-x:auto;max-width:100%;margin:1em 0 .3em}
table{border-collapse:collapse;font-size:12px}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right;white-space:nowrap}
th{background:#f0f0f0}
tr>:first-child{position:sticky;left:0;background:#fff;text-align:left;box-shadow:1px 0 0 #ccc}
tr>th:first-child{background:#f0f0f0}
figure{margin:1.5em 0}
img{display:block;max-width:100%;height:auto;margin:0 auto}
figcaption,p.caption{font-size:.9em;color:#444;margin-top:.3em}
@media print{
@page{margin:15mm}
body{max-width:none;margin:0;padding:0;font-size:10pt}
.table-scroll{overflow:visible}
table{font-size:7pt;width:100%}
td,th{padding:1px 3px}
th,tr>:first-child{white-space:normal;overflow-wrap:anywhere}
tr>:first-child{position:static;box-shadow:none}
*{background:transparent!important;color:#000!important}
h1,h2,h3{break-after:avoid}
figure,tr,p.caption{break-inside:avoid}
img{max-height:24cm}
}
"""


def md_html(text: str, out: Path) -> str:
    """``text`` (CommonMark with tables) as one self-contained HTML page.

    Raw HTML in the Markdown is shown as text, never passed through. Every image ``![alt](file)``
    is read from ``out`` and inlined as a data: URI (a missing file is a ``FileNotFoundError``
    naming it). Tables sit in a ``div.table-scroll`` that scrolls sideways with the first column
    frozen. An image alone in its paragraph, with the caption paragraph under it (see
    :class:`Captions`), becomes ``<figure>`` with ``<figcaption>``; a table's caption is a
    ``p.caption``. Each heading gets an id for links ``[Section](#id)``: its text (without the
    Markdown marks) lower-cased, every run of characters other than a-z and 0-9 turned into one
    '-', '-' stripped from the ends ("## 1. The populations" -> ``1-the-populations``), and
    ``-2``, ``-3``... on a repeat. The page's title is the first level-1 heading. A print
    stylesheet drops the scrolling, keeps figures and headings with what follows, and prints no
    backgrounds.
    """
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = md.parse(text)
    _mark_up(tokens)
    rules, plain = md.renderer.rules, md.renderer.renderToken

    def paragraph_open(tokens, i, options, env):
        role = tokens[i].meta.get("role")
        if role == "figure":
            return "<figure>"
        if role == "figcaption":
            return "<figcaption>"
        return plain(tokens, i, options, env)

    def paragraph_close(tokens, i, options, env):
        role = tokens[i].meta.get("role")
        if role == "figure":
            return "" if tokens[i].meta.get("captioned") else "</figure>\n"
        if role == "figcaption":
            return "</figcaption></figure>\n"
        return plain(tokens, i, options, env)

    def image(tokens, i, options, env):
        tok = tokens[i]
        src = tok.attrGet("src")
        path = out / str(src)
        if not path.is_file():
            raise FileNotFoundError(f"report.html: the image {src!r} of the Markdown is not in {out}")
        mime = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
        tok.attrSet("src", f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode()}")
        return md.renderer.image(tokens, i, options, env)

    rules["paragraph_open"], rules["paragraph_close"], rules["image"] = paragraph_open, paragraph_close, image
    rules["table_open"] = lambda *a: '<div class="table-scroll"><table>\n'
    rules["table_close"] = lambda *a: "</table></div>\n"
    body = md.renderer.render(tokens, md.options, {})
    h1 = next((_plain(tokens[i + 1]) for i, t in enumerate(tokens) if t.type == "heading_open" and t.tag == "h1"),
              "suspopt report")  # fmt: skip
    return (
        f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        f"<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{html.escape(h1)}</title><style>{STYLE}</style></head>\n<body>\n{body}</body></html>\n"
    )


def heading_id(text: str) -> str:
    """The anchor of a heading of plain text ``text``: see :func:`md_html`."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def _mark_up(tokens) -> None:
    """Heading ids, and the roles of image and caption paragraphs, set on the parsed tokens."""
    seen: dict = {}
    for i, tok in enumerate(tokens):
        if tok.type == "heading_open":
            base = heading_id(_plain(tokens[i + 1]))
            seen[base] = seen.get(base, 0) + 1
            tok.attrSet("id", base if seen[base] == 1 else f"{base}-{seen[base]}")
        if tok.type != "paragraph_open" or tok.hidden:
            continue
        if _is_image(tokens[i + 1]):
            tok.meta["role"] = tokens[i + 2].meta["role"] = "figure"
        elif CAPTION.match(tokens[i + 1].content) and i > 0:
            before = tokens[i - 1]
            if before.type == "table_close":
                tok.attrSet("class", "caption")
            elif before.type == "paragraph_close" and before.meta.get("role") == "figure":
                before.meta["captioned"] = True
                tok.meta["role"] = tokens[i + 2].meta["role"] = "figcaption"


def _plain(inline) -> str:
    """The text of an inline token without its Markdown marks (backticks, emphasis)."""
    kids = inline.children or []
    return "".join(" " if c.type == "softbreak" else c.content for c in kids if c.type in ("text", "code_inline", "softbreak"))


def _is_image(inline) -> bool:
    """Whether a paragraph's inline content is one image and nothing else."""
    kids = [c for c in inline.children or [] if not (c.type == "text" and not c.content.strip())]
    return len(kids) == 1 and kids[0].type == "image"
