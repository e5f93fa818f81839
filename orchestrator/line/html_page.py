"""Self-contained HTML pages of the line layer (``report.html`` of a run, ``index.html`` of a
study): one file, its style inline, links and images relative to the page, no script and no
network, so that the folder reads the same from a disk, a zip or a web server.

Plain string building with :func:`html.escape` on every value that comes from a file; nothing
here knows what a run or a study is (:mod:`ocsim.line.report_page`,
:mod:`ocsim.line.study.page`).
"""

from __future__ import annotations

import html
import math
import os
from pathlib import Path
from typing import Iterable, Sequence

__all__ = ["esc", "page", "table", "figure", "link", "number", "relative", "write_page"]

#: the style of every page: readable on a phone and on a wide screen, nothing wider than the
#: window (wide tables scroll inside their own box, long lines of code wrap)
CSS = """
:root { --ink: #1f2328; --muted: #59636e; --line: #d1d9e0; --bg: #f6f8fa;
        --ok: #1a7f37; --bad: #cf222e; --warn: #9a6700; }
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif;
       color: var(--ink); background: #fff; }
main { max-width: 1180px; margin: 0 auto; padding: 1.2rem 1.2rem 3rem; }
h1 { font-size: 1.55rem; margin: 0.2rem 0 0.4rem; line-height: 1.25; }
h2 { font-size: 1.2rem; margin: 2rem 0 0.6rem; padding-bottom: 0.25rem;
     border-bottom: 1px solid var(--line); }
h3 { font-size: 1.02rem; margin: 1.3rem 0 0.4rem; }
p, li { max-width: 75ch; }
.sub { color: var(--muted); margin: 0 0 0.8rem; }
.note { border-left: 4px solid var(--warn); background: #fff8c5; padding: 0.5rem 0.8rem;
        margin: 0.8rem 0; max-width: 75ch; }
.scroll { overflow-x: auto; max-width: 100%; margin: 0.4rem 0 0.8rem; }
table { border-collapse: collapse; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid var(--line); padding: 0.25rem 0.55rem; text-align: left;
         vertical-align: top; }
th { background: var(--bg); font-weight: 600; }
td.num { text-align: right; white-space: nowrap; }
.wrap { overflow-wrap: anywhere; }
.in { color: var(--ok); font-weight: 600; }
.out { color: var(--bad); font-weight: 600; }
.na { color: var(--muted); }
.warn { color: var(--warn); font-weight: 600; }
h3 code { font-weight: normal; font-size: 0.8rem; margin-left: 0.4rem; }
figure { margin: 1rem 0 1.6rem; }
figure img { display: block; max-width: 100%; height: auto; border: 1px solid var(--line); }
figcaption { color: var(--muted); font-size: 0.92rem; margin-top: 0.3rem; max-width: 90ch; }
.claim { border: 1px solid var(--line); border-radius: 6px; padding: 0.5rem 0.8rem;
         margin: 0.5rem 0; max-width: 90ch; background: var(--bg); }
.verdict { font-weight: 600; }
pre { background: var(--bg); border: 1px solid var(--line); padding: 0.6rem 0.8rem;
      white-space: pre-wrap; overflow-wrap: anywhere; font-size: 0.85rem; max-height: 36rem;
      overflow-y: auto; }
code { font-size: 0.9em; }
p code, li code { overflow-wrap: anywhere; }
td.key { white-space: nowrap; }
th.num { text-align: right; }
a { color: #0969da; }
nav { font-size: 0.92rem; margin: 0.4rem 0 1rem; }
nav a { margin-right: 0.9rem; }
footer { color: var(--muted); font-size: 0.85rem; margin-top: 2.5rem; }
"""


def esc(value) -> str:
    """``value`` as HTML text (quotes escaped: also safe inside an attribute)."""
    return html.escape("" if value is None else str(value), quote=True)


def number(value, fmt: str = "{:.4g}") -> str:
    """A number as text for a cell ("—" for None or NaN)."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not math.isfinite(value):
            return "—"
        return fmt.format(value)
    return str(value)


def relative(target: Path, page_dir: Path) -> str:
    """``target`` as a URL relative to the folder of the page (forward slashes, escaped)."""
    rel = os.path.relpath(Path(target).resolve(), Path(page_dir).resolve())
    return esc(Path(rel).as_posix())


def link(target: Path, page_dir: Path, text) -> str:
    return f'<a href="{relative(target, page_dir)}">{esc(text)}</a>'


def table(headers: Sequence[str], rows: Iterable[Sequence], numeric: Sequence[bool] = (), *,
          key_column: bool = False) -> str:
    """An HTML table; cells are HTML already (escape values with :func:`esc`), ``numeric[i]``
    right-aligns column i, ``key_column`` keeps the first column on one line (names). Wrapped
    in a box that scrolls sideways if the window is narrower."""
    head = "".join(f'<th class="num">{h}</th>' if i < len(numeric) and numeric[i] else f"<th>{h}</th>"
                   for i, h in enumerate(headers))
    body = []
    for row in rows:
        cells = []
        for i, cell in enumerate(row):
            cls = ' class="num"' if i < len(numeric) and numeric[i] else (
                ' class="key"' if i == 0 and key_column else "")
            cells.append(f"<td{cls}>{cell}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return (f'<div class="scroll"><table><thead><tr>{head}</tr></thead><tbody>'
            + "\n".join(body) + "</tbody></table></div>")


def figure(image: Path, page_dir: Path, caption_html: str, alt: str) -> str:
    """An image with its caption; the image links to itself (full size)."""
    src = relative(image, page_dir)
    return (f'<figure><a href="{src}"><img src="{src}" alt="{esc(alt)}" loading="eager"></a>'
            f"<figcaption>{caption_html}</figcaption></figure>")


def page(title: str, body_html: str, *, subtitle: str = "") -> str:
    """A whole page: ``title`` in the head and as the heading, the style inline."""
    sub = f'<p class="sub">{subtitle}</p>' if subtitle else ""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{esc(title)}</title><style>{CSS}</style></head>\n<body><main>"
            f"<h1>{esc(title)}</h1>{sub}\n{body_html}\n"
            "<footer>Written by ocsim; a static page (no script, no network): "
            "every link is relative to this folder.</footer></main></body></html>\n")


def write_page(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path
