"""The report as data: sections of paragraphs, tables and figures, rendered to Markdown, HTML
and LaTeX from one model so that every format shows the same numbers, formatted the same way.

A :class:`Table` holds raw values (``report.json`` keeps them unrounded) and, per column, how
to show them. Numbers are written as plain ASCII (``-1.03``, ``< 0.001``), so a LaTeX table also
works with siunitx ``S`` columns.
"""

from __future__ import annotations

import html
import math
import re
from dataclasses import dataclass, field
from typing import Literal

from mad_data.core.catalog import Report
from mad_data.core.options.report import Formats  # with the options it is made from (core: the config file's schema)

Kind = Literal["text", "int", "float", "stat", "p", "bool"]
MISSING = {"md": "–", "tex": "--", "html": "–"}


def format_value(value, kind: Kind, formats: Formats, decimals: int | None = None) -> str | None:
    """The shown text of one value; None for a missing value (each renderer has its own dash)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    if kind == "text":
        return str(value)
    if kind == "bool":
        return "yes" if value else "no"
    if kind == "int":
        return str(int(value))
    if kind == "p":
        floor = 10.0**-formats.p_decimals
        if value < floor:
            return f"< {floor:.{formats.p_decimals}f}"
        return f"{value:.{formats.p_decimals}f}"
    places = decimals if decimals is not None else (formats.stat_decimals if kind == "stat" else formats.decimals)
    text = f"{float(value):.{places}f}"
    if re.fullmatch(r"-0\.?0*", text):  # no negative zero after rounding
        text = text[1:]
    return text


@dataclass(frozen=True)
class Column:
    name: str  # key in report.json
    label: str  # header shown
    kind: Kind = "float"
    unit: str | None = None  # shown in the header: "speed (m/s)"
    decimals: int | None = None  # overrides the kind's default
    latex: str | None = None  # column type in LaTeX (default: l for text, r for numbers)

    def header(self) -> str:
        return f"{self.label} ({self.unit})" if self.unit else self.label

    def json(self) -> dict:
        return {"name": self.name, "label": self.label, "kind": self.kind, "unit": self.unit, "decimals": self.decimals}


@dataclass
class Table:
    name: str  # file stem: tables/<name>.tex
    caption: str
    columns: list[Column]
    rows: list[list]
    notes: list[str] = field(default_factory=list)

    def cells(self, formats: Formats, target: str) -> list[list[str]]:
        out = []
        for row in self.rows:
            line = []
            for column, value in zip(self.columns, row, strict=True):
                text = format_value(value, column.kind, formats, column.decimals)
                line.append(MISSING[target] if text is None else text)
            out.append(line)
        return out

    def json(self) -> dict:
        return {
            "caption": self.caption,
            "columns": [c.json() for c in self.columns],
            "rows": [dict(zip((c.name for c in self.columns), row, strict=True)) for row in self.rows],
            "notes": self.notes,
        }


@dataclass
class Figure:
    name: str  # figures/<name>.png and .pdf
    caption: str
    files: list[str] = field(default_factory=list)


@dataclass
class Paragraph:
    text: str


@dataclass
class Section:
    key: str  # cohort, evaluation, demonstrations, humaneval
    title: str
    blocks: list = field(default_factory=list)  # Paragraph | Table | Figure | (level, heading) tuples
    numbers: dict = field(default_factory=dict)  # every number the prose shows

    def add(self, block) -> None:
        self.blocks.append(block)

    def heading(self, text: str) -> None:
        self.blocks.append(("heading", text))

    def tables(self) -> list[Table]:
        return [b for b in self.blocks if isinstance(b, Table)]

    def figures(self) -> list[Figure]:
        return [b for b in self.blocks if isinstance(b, Figure)]


# -- Markdown ----------------------------------------------------------------------------------


_CODE_SPAN = re.compile(r"(`[^`]*`)")
_TAG_START = re.compile(r"<(?=[A-Za-z/!?])")


def md_text(text: str) -> str:
    """Text for a Markdown page with no HTML in it: a ``<`` that could open a tag (a run folder
    named ``<img onerror=…>``) becomes ``&lt;``; code spans, shown literally anyway, and a plain
    ``<`` or ``>`` (``n >= 25``) stay as they are."""
    if "<" not in text:
        return text
    parts = _CODE_SPAN.split(text)
    return "".join(part if i % 2 else _TAG_START.sub("&lt;", part) for i, part in enumerate(parts))


def _md_cell(text: str) -> str:
    return md_text(text).replace("|", "\\|").replace("\n", " ")


def table_markdown(table: Table, formats: Formats) -> str:
    header = [_md_cell(c.header()) for c in table.columns]
    align = ["---" if c.kind in ("text", "bool") else "---:" for c in table.columns]
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(align) + " |"]
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in table.cells(formats, "md")]
    return "\n".join(lines)


def slug(text: str) -> str:
    """The anchor GitHub (and most Markdown viewers) give a heading: lower case, punctuation
    dropped, spaces as hyphens."""
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


def outline(sections: list[Section]) -> list[tuple[int, str, str]]:
    """(level, heading, anchor) of every section and sub-heading, in page order; an anchor
    repeated gets ``-1``, ``-2`` as GitHub numbers them (the HTML uses the same ids)."""
    seen: dict[str, int] = {}
    out = []
    for section in sections:
        headings = [(2, section.title)] + [(3, b[1]) for b in section.blocks if isinstance(b, tuple)]
        for level, text in headings:
            base = slug(text)
            count = seen.get(base, 0)
            seen[base] = count + 1
            out.append((level, text, base if count == 0 else f"{base}-{count}"))
    return out


def _contents_markdown(sections: list[Section]) -> list[str]:
    lines = ["## Contents", ""]
    for level, text, anchor in outline(sections):
        lines.append(f"{'  ' * (level - 2)}- [{_md_cell(text)}](#{anchor})")
    return lines + [""]


def render_markdown(title: str, preamble: list[str], sections: list[Section], formats: Formats) -> str:
    out = [f"# {md_text(title)}", ""]
    for line in preamble:
        out += [md_text(line), ""]
    if sections:
        out += _contents_markdown(sections)
    for section in sections:
        out += [f"## {md_text(section.title)}", ""]
        for block in section.blocks:
            if isinstance(block, tuple):
                out += [f"### {md_text(block[1])}", ""]
            elif isinstance(block, Paragraph):
                out += [md_text(block.text), ""]
            elif isinstance(block, Table):
                out += [f"**Table {block.name}.** {md_text(block.caption)}", "", table_markdown(block, formats), ""]
                out += [f"*{md_text(note)}*" for note in block.notes] + ([""] if block.notes else [])
                tex = Report.rel_table(block.name)
                out += [f"LaTeX: [`{tex}`]({tex})", ""]
            elif isinstance(block, Figure):
                png, pdf = Report.rel_figure(block.name, "png"), Report.rel_figure(block.name, "pdf")
                out += [
                    f"![{md_text(block.caption)}]({png})",
                    "",
                    f"*Figure {block.name}.* {md_text(block.caption)} ([PNG]({png}), [PDF]({pdf}))",
                    "",
                ]
    return "\n".join(out).rstrip("\n") + "\n"


# -- LaTeX -------------------------------------------------------------------------------------

_LATEX_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "<": "$<$",
    ">": "$>$",
}
_LATEX_TEXT = {
    "–": "--",
    "—": "---",
    "−": "-",
    "±": r"$\pm$",
    "×": r"$\times$",
    "Σ": r"$\Sigma$",
    "χ²": r"$\chi^2$",
    "χ": r"$\chi$",
    "²": r"$^2$",
    "≥": r"$\geq$",
    "≤": r"$\leq$",
    "…": r"\dots{}",
    "’": "'",
    "‘": "`",
    "“": "``",
    "”": "''",
    "δ": r"$\delta$",
    "λ": r"$\lambda$",
}


def latex_escape(text: str) -> str:
    out = "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)
    for plain, latex in sorted(_LATEX_TEXT.items(), key=lambda kv: -len(kv[0])):
        out = out.replace(plain, latex)
    return out


def table_latex(table: Table, formats: Formats, float_env: bool = True) -> str:
    """A booktabs table; ``float_env`` wraps the tabular in a ``table`` float with caption and
    label ``tab:<name>``."""
    spec = "".join(c.latex or ("l" if c.kind in ("text", "bool") else "r") for c in table.columns)
    body = [
        f"\\begin{{tabular}}{{{spec}}}",
        "\\toprule",
        " & ".join(latex_escape(c.header()) for c in table.columns) + " \\\\",
        "\\midrule",
    ]
    for row in table.cells(formats, "tex"):
        body.append(" & ".join(c if c == MISSING["tex"] else latex_escape(c) for c in row) + " \\\\")
    body += ["\\bottomrule", "\\end{tabular}"]
    lines = [f"% {table.name}: generated by mad-data report; requires \\usepackage{{booktabs}}"]
    if not float_env:
        return "\n".join(lines + body) + "\n"
    lines += [
        "\\begin{table}[htbp]",
        "\\centering",
        "\\small",
        f"\\caption{{{latex_escape(table.caption)}}}",
        f"\\label{{tab:{table.name}}}",
        *body,
    ]
    for note in table.notes:
        lines.append(f"\\par\\smallskip{{\\footnotesize {latex_escape(note)}}}")
    lines.append("\\end{table}")
    return "\n".join(lines) + "\n"


# -- HTML --------------------------------------------------------------------------------------

_CSS = """body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:72rem;margin:2rem auto;
padding:0 1rem;color:#222;line-height:1.45}table{border-collapse:collapse;margin:.5rem 0 1.5rem;font-size:.88rem}
th,td{padding:.2rem .6rem;border-bottom:1px solid #ddd;vertical-align:top}th{border-bottom:2px solid #444;
text-align:left}td.n{text-align:right;font-variant-numeric:tabular-nums}caption{caption-side:top;text-align:left;
font-weight:600;padding-bottom:.3rem}figure{margin:1rem 0 2rem}img{max-width:100%}figcaption{font-size:.9rem}
.note{font-size:.85rem;color:#555}.wide{overflow-x:auto;max-width:100%}td.n,td.p{white-space:nowrap}
nav.contents{border:1px solid #ddd;padding:.4rem 1rem;margin:1rem 0 2rem}nav.contents ol{margin:.2rem 0;padding-left:1.4rem}
h2 a.top,h3 a.top{font-size:.75rem;font-weight:400;margin-left:.6rem;color:#777}
@media (max-width:40rem){body{margin:1rem auto}table{font-size:.8rem}h1{font-size:1.5rem}h2{font-size:1.25rem}}"""


def table_html(table: Table, formats: Formats) -> str:
    classes = [("n p" if c.kind == "p" else "n") if c.kind not in ("text", "bool") else "" for c in table.columns]
    lines = [
        '<div class="wide">',  # a table wider than a phone scrolls inside its box, not the page
        f'<table id="tab-{html.escape(table.name)}">',
        f"<caption>Table {html.escape(table.name)}. {html.escape(table.caption)}</caption>",
        "<thead><tr>" + "".join(f"<th>{html.escape(c.header())}</th>" for c in table.columns) + "</tr></thead>",
        "<tbody>",
    ]
    for row in table.cells(formats, "html"):
        cells = "".join(
            f'<td class="{k}">{html.escape(v)}</td>' if k else f"<td>{html.escape(v)}</td>"
            for v, k in zip(row, classes, strict=True)
        )
        lines.append(f"<tr>{cells}</tr>")
    lines.append("</tbody></table></div>")
    lines += [f'<p class="note">{html.escape(note)}</p>' for note in table.notes]
    return "\n".join(lines)


def render_html(
    title: str, preamble: list[str], sections: list[Section], formats: Formats, images: dict[str, str]
) -> str:
    """A self-contained page: ``images`` maps a figure name to its PNG as base64."""
    out = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{_CSS}</style>",
        "</head>",
        "<body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    out += [f"<p>{_inline(line)}</p>" for line in preamble]
    anchors = iter(outline(sections))
    if sections:
        out.append(_contents_html(sections))
    top = '<a class="top" href="#contents">contents</a>'
    for section in sections:
        anchor = next(anchors)[2]
        # the section's key stays an anchor too (links made before the contents existed)
        out.append(f'<h2 id="{anchor}"><span id="{section.key}"></span>{html.escape(section.title)}{top}</h2>')
        for block in section.blocks:
            if isinstance(block, tuple):
                out.append(f'<h3 id="{next(anchors)[2]}">{html.escape(block[1])}{top}</h3>')
            elif isinstance(block, Paragraph):
                out.append(f"<p>{_inline(block.text)}</p>")
            elif isinstance(block, Table):
                out.append(table_html(block, formats))
            elif isinstance(block, Figure):
                data = images.get(block.name)
                image = (
                    f'<img alt="{html.escape(block.caption)}" src="data:image/png;base64,{data}">'
                    if data
                    else "<p>(figure not drawn)</p>"
                )
                out.append(
                    f'<figure id="fig-{html.escape(block.name)}">{image}<figcaption>Figure '
                    f"{html.escape(block.name)}. {html.escape(block.caption)}</figcaption></figure>"
                )
    out += ["</body>", "</html>"]
    return "\n".join(out) + "\n"


def _contents_html(sections: list[Section]) -> str:
    """The page's table of contents: the sections, each with its sub-headings."""
    lines = ['<nav class="contents" id="contents"><strong>Contents</strong>', "<ol>"]
    open_sub = False
    for level, text, anchor in outline(sections):
        link = f'<a href="#{anchor}">{html.escape(text)}</a>'
        if level == 2:
            if open_sub:
                lines.append("</ol></li>")
                open_sub = False
            elif len(lines) > 2:
                lines.append("</li>")
            lines.append(f"<li>{link}")
        else:
            if not open_sub:
                lines.append("<ol>")
                open_sub = True
            lines.append(f"<li>{link}</li>")
    lines.append("</ol></li>" if open_sub else "</li>")
    lines += ["</ol>", "</nav>"]
    return "\n".join(lines)


def _inline(text: str) -> str:
    """Escape, then the little Markdown the prose uses: `code` and **bold**."""
    escaped = html.escape(text)
    escaped = re.sub(r"`([^`]+)`", r"<code>\1</code>", escaped)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", escaped)
