"""HTML building blocks: escaping, tables, figures and the page, with inline CSS.

Every report is one self-contained file: the style sheet is inline and the figures are PNG
``data:`` URIs, so a report can be mailed, archived or opened on a phone without a server. The
page is responsive (tables scroll sideways on a narrow screen, figures shrink to fit) and has
print styles (no navigation, no page break inside a figure or a table row). Nothing here
reads a clock: the same sections give the same bytes.
"""

from __future__ import annotations

import base64
import html
import textwrap
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

CSS = """
:root { --ink: #1d2430; --muted: #5b6472; --line: #d8dde5; --accent: #2b6cb0; --warn: #b7791f;
  --bad: #c53030; --paper: #ffffff; --band: #f4f6f9; }
* { box-sizing: border-box; }
html { -webkit-text-size-adjust: 100%; }
body { margin: 0; color: var(--ink); background: var(--paper);
  font: 16px/1.5 "DejaVu Sans", system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; }
header, main, footer { max-width: 1100px; margin: 0 auto; padding: 0 16px; }
header { padding-top: 20px; border-bottom: 3px solid var(--accent); }
h1 { font-size: 1.6rem; margin: 0 0 4px; }
h2 { font-size: 1.25rem; margin: 28px 0 8px; padding-bottom: 4px;
  border-bottom: 1px solid var(--line); }
h3 { font-size: 1.05rem; margin: 18px 0 6px; }
p.lead { color: var(--muted); margin: 0 0 12px; }
nav ul { list-style: none; padding: 0; margin: 8px 0 12px; display: flex; flex-wrap: wrap;
  gap: 6px 14px; }
nav a { color: var(--accent); text-decoration: none; font-size: 0.92rem; }
nav a:hover { text-decoration: underline; }
section { margin-bottom: 12px; }
.scroll { overflow-x: auto; -webkit-overflow-scrolling: touch; margin: 8px 0; }
table { border-collapse: collapse; font-size: 0.9rem; min-width: 50%; }
th, td { border: 1px solid var(--line); padding: 4px 8px; text-align: left;
  vertical-align: top; }
th { background: var(--band); font-weight: 600; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.paper { color: var(--muted); }
tr:nth-child(even) td { background: #fafbfc; }
td ul { margin: 0; padding-left: 18px; }
figure { margin: 12px 0; }
figure img { display: block; max-width: 100%; height: auto; border: 1px solid var(--line); }
.pair { display: grid; grid-template-columns: repeat(auto-fit, minmax(320px, 1fr));
  gap: 0 16px; }
figcaption { color: var(--muted); font-size: 0.88rem; margin-top: 4px; }
.cards { display: grid; grid-template-columns: repeat(auto-fill, minmax(150px, 1fr));
  gap: 10px; margin: 10px 0; }
.card { background: var(--band); border-radius: 6px; padding: 10px 12px; }
.card .value { font-size: 1.5rem; font-weight: 700; }
.card .label { color: var(--muted); font-size: 0.85rem; }
.note { color: var(--muted); font-style: italic; }
.warn { color: var(--warn); }
.bad { color: var(--bad); }
.ok { color: #2f855a; }
code, pre { font-family: "DejaVu Sans Mono", ui-monospace, monospace; font-size: 0.82rem; }
code { background: var(--band); padding: 1px 4px; border-radius: 3px; word-break: break-word; }
pre { background: var(--band); padding: 10px; overflow-x: auto; white-space: pre-wrap;
  word-break: break-word; border-radius: 4px; }
details summary { color: var(--accent); cursor: pointer; font-size: 0.88rem; }
footer { color: var(--muted); font-size: 0.85rem; border-top: 1px solid var(--line);
  margin-top: 24px; padding-bottom: 24px; }
@media (max-width: 600px) {
  body { font-size: 15px; }
  h1 { font-size: 1.3rem; }
  th, td { padding: 3px 5px; }
  table.wide { min-width: 900px; }
}
@media print {
  nav { display: none; }
  body { font-size: 11pt; }
  header, main, footer { max-width: none; padding: 0; }
  a { color: inherit; text-decoration: none; }
  h2 { break-after: avoid; }
  figure, tr, .card { break-inside: avoid; }
  .scroll { overflow: visible; }
  pre { white-space: pre-wrap; }
}
"""


def esc(value: object) -> str:
    """``value`` as HTML text, quotes escaped."""
    return html.escape("" if value is None else str(value), quote=True)


@dataclass(frozen=True)
class Cell:
    """A table cell with its own class (``num``, ``paper``...) and pre-escaped HTML."""

    html: str
    css: str = ""


def cell(value: object, css: str = "") -> Cell:
    return Cell(esc(value), css)


def num(value: float | int | None, digits: int = 2) -> Cell:
    """A right-aligned number; ``n/a`` for a missing or NaN value."""
    if value is None or (isinstance(value, float) and value != value):
        return Cell("n/a", "num")
    if isinstance(value, int):
        return Cell(f"{value:,}", "num")
    return Cell(f"{value:.{digits}f}", "num")


def _td(value: object, tag: str = "td") -> str:
    if isinstance(value, Cell):
        css = f' class="{value.css}"' if value.css else ""
        return f"<{tag}{css}>{value.html}</{tag}>"
    return f"<{tag}>{esc(value)}</{tag}>"


def table(headers: Sequence[object], rows: Iterable[Sequence[object]],
          caption: str = "", wide: bool = False) -> str:
    """A table in a sideways-scrolling box; cells are text or :class:`Cell`.

    A ``wide`` table keeps readable columns on a phone and scrolls sideways instead.
    """
    head = "".join(_td(h, "th") for h in headers)
    thead = f"<thead><tr>{head}</tr></thead>" if headers else ""
    body = "\n".join("<tr>" + "".join(_td(v) for v in row) + "</tr>" for row in rows)
    cap = f"<caption>{esc(caption)}</caption>" if caption else ""
    css = ' class="wide"' if wide else ""
    return (f'<div class="scroll"><table{css}>{cap}{thead}\n'
            f"<tbody>\n{body}\n</tbody></table></div>")


def figure(png: bytes, alt: str, caption: str = "") -> str:
    """A PNG inline as a ``data:`` URI, with alt text and a caption."""
    data = base64.b64encode(png).decode("ascii")
    cap = f"<figcaption>{esc(caption)}</figcaption>" if caption else ""
    return f'<figure><img src="data:image/png;base64,{data}" alt="{esc(alt)}">{cap}</figure>'


def pair(*items: str) -> str:
    """Figures side by side where the screen is wide enough, stacked on a phone."""
    return '<div class="pair">' + "".join(items) + "</div>"


def cards(items: Sequence[tuple[str, object]]) -> str:
    """Headline numbers as cards: (label, value)."""
    parts = [f'<div class="card"><div class="value">{esc(v)}</div>'
             f'<div class="label">{esc(k)}</div></div>' for k, v in items]
    return '<div class="cards">' + "".join(parts) + "</div>"


def para(text: str, css: str = "") -> str:
    return f'<p class="{css}">{esc(text)}</p>' if css else f"<p>{esc(text)}</p>"


def not_run(what: str, command: str) -> str:
    """The placeholder of a section whose experiment has not run."""
    return (f'<p class="note">{esc(what)}: not run yet: <code>{esc(command)}</code></p>')


def sql_block(sql: str) -> str:
    """The query behind a figure or a table, folded away: `awh sql` gives the same rows."""
    text = textwrap.dedent(sql).strip()
    return f"<details><summary>The query</summary><pre>{esc(text)}</pre></details>"


def pre(text: str) -> str:
    return f"<pre>{esc(text)}</pre>"


@dataclass(frozen=True)
class Section:
    """One titled part of a report; ``body`` is HTML."""

    anchor: str
    title: str
    body: str


FACTS_META = "awh-facts"
"""Name of the ``<meta>`` that holds a page's facts for the index."""


def page(title: str, lead: str, sections: Sequence[Section], footer: str = "",
         back_link: str | None = None, facts: str | None = None) -> str:
    """The whole document: head with inline CSS, table of contents, sections, footer.

    ``facts`` (JSON) goes into the head as ``<meta name="awh-facts">``: what the index shows of
    this page, read back from the page itself (:mod:`reports.index`)."""
    toc = "".join(f'<li><a href="#{esc(s.anchor)}">{esc(s.title)}</a></li>' for s in sections)
    back = (f'<p><a href="{esc(back_link)}">&larr; all reports</a></p>' if back_link else "")
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{esc(title)}</title>",
        *([f'<meta name="{FACTS_META}" content="{esc(facts)}">'] if facts is not None else []),
        f"<style>{CSS}</style>",
        "</head>",
        "<body>",
        f"<header>{back}<h1>{esc(title)}</h1>",
        f'<p class="lead">{esc(lead)}</p>',
        f"<nav><ul>{toc}</ul></nav></header>",
        "<main>",
    ]
    for s in sections:
        parts.append(f'<section id="{esc(s.anchor)}"><h2>{esc(s.title)}</h2>\n{s.body}\n'
                     "</section>")
    parts += ["</main>", f"<footer>{footer}</footer>", "</body>", "</html>", ""]
    return "\n".join(parts)
