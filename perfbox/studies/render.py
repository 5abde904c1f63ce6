"""Rendering a report's sections as Markdown and as a self-contained HTML page.

A report is a title and a sequence of :class:`ReportSection` (paragraphs,
key/value items, a table, a figure). Every text is escaped: a study name or an
error message holding ``<script>`` stays text in both renderings.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd


def md_text(text: object) -> str:
    """Text for Markdown with ``&``, ``<`` and ``>`` as entities, so that a study
    name or an error message holding ``<script>`` stays text when the report
    is rendered to HTML."""
    return html.escape(str(text), quote=False)


def _cell(value: object) -> str:
    text = "" if value is None else str(value)
    if isinstance(value, float) and not np.isfinite(value):
        text = ""
    return md_text(" ".join(text.split())).replace("|", "\\|")


def markdown_table(frame: pd.DataFrame, *, index: bool = True) -> str:
    """Render a DataFrame as a GitHub-flavoured Markdown table."""
    headers = ([str(frame.index.name or "")] if index else []) + [str(c) for c in frame.columns]
    rows = []
    for label, row in zip(frame.index, frame.itertuples(index=False), strict=True):
        rows.append(([_cell(label)] if index else []) + [_cell(v) for v in row])
    lines = ["| " + " | ".join(_cell(h) for h in headers) + " |",
             "|" + "|".join(["---"] * len(headers)) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


@dataclass(frozen=True)
class ReportSection:
    """One section of a report: paragraphs, key/value items, a table or a figure."""

    title: str
    paragraphs: tuple[str, ...] = ()
    items: tuple[tuple[str, str], ...] = ()
    table: pd.DataFrame | None = None
    figure: str | None = None
    caption: str = ""


def render_markdown(title: str, sections: Sequence[ReportSection], *,
                    figure_files: Mapping[str, str]) -> str:
    """Render a report as Markdown; figures link to ``figure_files[name]``.

    Every text (title, paragraphs, items, table cells, captions) has ``&``,
    ``<``, ``>`` written as entities (:func:`md_text`): no raw HTML passes through.
    """
    esc = md_text
    out = [f"# {esc(title)}", ""]
    for section in sections:
        out += [f"## {esc(section.title)}", ""]
        for paragraph in section.paragraphs:
            out += [esc(paragraph), ""]
        if section.items:
            out += [f"- **{esc(key)}**: {esc(value)}" for key, value in section.items] + [""]
        if section.table is not None:
            out += [markdown_table(section.table), ""]
        if section.figure is not None and section.figure in figure_files:
            caption = esc(section.caption or section.figure)
            out += [f"![{caption}]({figure_files[section.figure]})", ""]
            if section.caption:
                out += [f"*{esc(section.caption)}*", ""]
    return "\n".join(out)


_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 70em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; }
img { max-width: 100%; }
figcaption { font-style: italic; margin-bottom: 1.5em; }
"""


def render_html(title: str, sections: Sequence[ReportSection], *,
                images: Mapping[str, bytes]) -> str:
    """Render a self-contained HTML report; figures are embedded as base64 PNG."""
    esc = html.escape
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           f"<title>{esc(title)}</title>", f"<style>{_CSS}</style>", "</head>", "<body>",
           f"<h1>{esc(title)}</h1>"]
    for section in sections:
        out.append(f"<h2>{esc(section.title)}</h2>")
        out += [f"<p>{esc(p)}</p>" for p in section.paragraphs]
        if section.items:
            out.append("<ul>")
            out += [f"<li><b>{esc(k)}</b>: {esc(v)}</li>" for k, v in section.items]
            out.append("</ul>")
        if section.table is not None:
            out.append(section.table.to_html(escape=True, na_rep="", border=0))
        if section.figure is not None and section.figure in images:
            data = base64.b64encode(images[section.figure]).decode("ascii")
            alt = esc(section.caption or section.figure)
            out += ["<figure>", f'<img alt="{alt}" src="data:image/png;base64,{data}">',
                    f"<figcaption>{esc(section.caption)}</figcaption>", "</figure>"]
    out += ["</body>", "</html>", ""]
    return "\n".join(out)
