"""report.html from report.md: rendered Markdown, inlined figures, captions, scrolling tables, print CSS."""

import base64
import re
from html.parser import HTMLParser

import pytest

from suspopt.report.markdown import heading_id, md_html, write_md_html

# the smallest valid PNG: 1x1 pixel, written by hand (signature, IHDR, IDAT, IEND)
PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU5ErkJggg=="
)

MD = """# Report on `thesis512`

## 1. The populations

A sentence with `inline code` and <b>raw html</b>.

- first point
- second point

| factor | r |
|---|---|
| castor_deg | 0.5 |

Table 1. The correlations.

![the sweep](fig.png)

Figure 1. The sweep, every row.

## 1. The populations
"""


class Tree(HTMLParser):
    """Every start tag with its attributes and the stack of open tags above it; the text of each tag."""

    VOID = {"img", "meta", "br", "hr"}

    def __init__(self):
        super().__init__()
        self.stack, self.tags, self.text = [], [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs), tuple(t for t, _ in self.stack)))
        if tag not in self.VOID:
            self.stack.append((tag, dict(attrs)))

    def handle_startendtag(self, tag, attrs):
        self.tags.append((tag, dict(attrs), tuple(t for t, _ in self.stack)))

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1][0] == tag, f"</{tag}> closes {self.stack[-1:]}"
        self.stack.pop()

    def handle_data(self, data):
        self.text.append((tuple(t for t, _ in self.stack), data))

    def find(self, tag):
        return [(attrs, parents) for t, attrs, parents in self.tags if t == tag]

    def text_in(self, tag):
        return "".join(d for parents, d in self.text if tag in parents)


@pytest.fixture
def page(tmp_path):
    (tmp_path / "fig.png").write_bytes(PNG)
    write_md_html(tmp_path, MD.splitlines(), ["a note"])
    html = (tmp_path / "report.html").read_text()
    tree = Tree()
    tree.feed(html)
    tree.close()
    assert not tree.stack, "every tag is closed"
    return html, tree


def test_markdown_is_rendered_not_copied(page):
    html, tree = page
    body = tree.text_in("body")
    assert "inline code" in tree.text_in("code")
    assert "`" not in body
    items = tree.find("li")
    assert len(items) == 2 and all("ul" in parents for _, parents in items)
    assert "first point" in tree.text_in("li") and "- first" not in body
    # raw HTML in the Markdown is text, not markup
    assert tree.find("b") == [] and "<b>raw html</b>" in body
    assert "Note: a note" in tree.text_in("p")


def test_tables_scroll_with_a_frozen_first_column_and_a_caption(page):
    html, tree = page
    (table,) = tree.find("table")
    assert "div" in table[1]
    containers = [a for a, _ in tree.find("div") if a.get("class") == "table-scroll"]
    assert len(containers) == 1
    css = re.search(r"<style>(.*)</style>", html, re.S).group(1)
    assert re.search(r"\.table-scroll\{[^}]*overflow-x:auto", css)
    assert re.search(r"tr>:first-child\{[^}]*position:sticky;left:0;background:#fff", css)
    captions = [a for a, _ in tree.find("p") if a.get("class") == "caption"]
    assert len(captions) == 1
    assert re.search(r'</table></div>\s*<p class="caption">Table 1\. The correlations\.</p>', html)


def test_figure_is_inlined_with_its_caption(page):
    html, tree = page
    (img,) = tree.find("img")
    attrs, parents = img
    assert parents[-1] == "figure" and attrs["alt"] == "the sweep"
    prefix = "data:image/png;base64,"
    assert attrs["src"].startswith(prefix)
    assert base64.b64decode(attrs["src"][len(prefix):]) == PNG
    (caption,) = tree.find("figcaption")
    assert caption[1][-1] == "figure"
    assert tree.text_in("figcaption") == "Figure 1. The sweep, every row."
    # the caption is not also left as a paragraph
    assert "Figure 1." not in tree.text_in("p")


def test_headings_anchors_title_and_print_css(page):
    html, tree = page
    ids = [a.get("id") for a, _ in tree.find("h1") + tree.find("h2")]
    assert ids == ["report-on-thesis512", "1-the-populations", "1-the-populations-2"]
    assert tree.text_in("title") == "Report on thesis512"
    print_css = html[html.index("@media print"):]
    assert "break-inside:avoid" in print_css and "break-after:avoid" in print_css
    assert ".table-scroll{overflow:visible}" in print_css


def test_heading_id_rule():
    assert heading_id("3. Fitted on one type, predicting it") == "3-fitted-on-one-type-predicting-it"
    assert heading_id("R² of max_rack_force_N") == "r-of-max-rack-force-n"


def test_a_missing_image_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"'gone\.png'.*" + re.escape(str(tmp_path))):
        md_html("# R\n\n![lost](gone.png)\n", tmp_path)


def test_cross_type_report_gives_the_verdict_first_and_captions_everything(tmp_path):
    import numpy as np
    from test_cross_type import population, study

    from suspopt.report.cross_type import write_cross_type_report

    a = population(120, centre=np.zeros(6), seed=3)
    b = population(120, centre=np.zeros(6), level=400.0, seed=4)
    write_cross_type_report(study(a, b, degrees=(1,)), tmp_path)
    md = (tmp_path / "report.md").read_text()
    heads = re.findall(r"(?m)^## (.*)$", md)
    assert heads[0] == "1. What holds and what does not" and heads[1:] == [
        "2. The populations", "3. Pooled, with the suspension type as a factor",
        "4. Fitted on one type, predicting the other",
    ]  # fmt: skip
    # the verdict sentence comes before any evidence table
    assert md.index("Holds up to a level shift") < md.index("\n|")
    html = (tmp_path / "report.html").read_text()
    tables = html.count("<table>")
    assert tables >= 4 and html.count('</table></div>\n<p class="caption">Table ') == tables
    assert re.findall(r'<p class="caption">Table (\d+)\.', html) == [str(i) for i in range(1, tables + 1)]
    assert html.count("<figure>") == 1 and "<figcaption>Figure 1. max_rack_force_N" in html


def test_table_cells_are_literal_text(tmp_path):
    import pandas as pd

    from suspopt.report.markdown import md_table

    term = "(castor_deg-3.254)*(castor_trail_mm-16.36)*(kpi_deg-13.03)"
    odd = "a|b `c` d\\e"
    html = md_html(md_table(pd.DataFrame({"estimate": [1.5, 2.5]}, index=[term, odd])), tmp_path)
    tree = Tree()
    tree.feed(html)
    cells = [d for parents, d in tree.text if parents[-1:] == ("td",)]
    # a product of three factors, not "castor_trail_mm-16.36" in italics; a pipe, not a new cell
    assert cells == [term, "1.5000", odd, "2.5000"]
    assert tree.find("em") == [] and tree.find("code") == []
