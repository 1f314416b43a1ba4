"""A small table model rendered as Markdown and as booktabs LaTeX (the paper's layout).

Column groups become ``\\multicolumn`` + ``\\cmidrule`` in LaTeX and a prefix of the column
label in Markdown (Markdown has a single header row).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field


@dataclass
class Cell:
    text: str
    bold: bool = False
    span: int = 1
    """Columns this cell covers (a centred ``\\multicolumn`` in LaTeX)."""


@dataclass
class Table:
    """One table: a label (``tab:...``), caption, column groups, columns and row sections."""

    label: str
    caption: str
    columns: list[str]
    """Column labels, the first one heads the row labels."""
    groups: list[tuple[str, int]] = field(default_factory=list)
    """(label, span) over the columns after the first; empty = no group row."""
    sections: list[list[list[Cell]]] = field(default_factory=list)
    """Row sections separated by rules; each row has one cell per column (spans counted)."""
    notes: list[str] = field(default_factory=list)
    """Lines printed under the table (interval methods, undefined counts, warnings)."""

    def add_section(self, rows: list[list[Cell]]) -> None:
        for r in rows:
            width = sum(c.span for c in r)
            if width != len(self.columns):
                raise ValueError(f"{self.label}: row of {width} columns, table has {len(self.columns)}")
        self.sections.append(rows)


def fmt(value: float, digits: int, signed: bool = False) -> str:
    """Fixed-point text; '-' for NaN; a leading '+' on positive numbers when ``signed``."""
    if value is None or not math.isfinite(value):
        return "–"
    text = f"{value:+.{digits}f}" if signed else f"{value:.{digits}f}"
    return text.replace("-", "−") if signed or value < 0 else text


def bold_best(cells: list[Cell], values: list[float], lower_is_better: bool) -> None:
    """Bold the cells holding the best finite value (ties all bold)."""
    finite = [v for v in values if v is not None and math.isfinite(v)]
    if len(finite) < 2:
        return
    best = min(finite) if lower_is_better else max(finite)
    for c, v in zip(cells, values):
        if v is not None and math.isfinite(v) and v == best:
            c.bold = True


def _md_cell(c: Cell) -> str:
    t = c.text.replace("|", "\\|")
    return f"**{t}**" if c.bold and t else t


def to_markdown(t: Table) -> str:
    header = list(t.columns)
    if len(t.groups) > 1:  # one group over everything says nothing per column
        i = 1
        for label, span in t.groups:
            for k in range(i, i + span):
                header[k] = f"{label} {header[k]}".strip() if label else header[k]
            i += span
    lines = [f"**{t.caption}**", "", "| " + " | ".join(header) + " |",
             "|" + "|".join(["---"] + [":---:"] * (len(header) - 1)) + "|"]
    for s, section in enumerate(t.sections):
        if s:
            lines.append("| " + " | ".join([""] * len(header)) + " |")
        for row in section:
            cells = []
            for c in row:
                cells += [_md_cell(c)] + [""] * (c.span - 1)
            lines.append("| " + " | ".join(cells) + " |")
    lines += [""] + [f"- {n}" for n in t.notes]
    return "\n".join(lines).rstrip() + "\n"


_LATEX_ESCAPE = {"&": r"\&", "%": r"\%", "#": r"\#", "_": r"\_", "$": r"\$"}


_LATEX_SYMBOLS = {
    "LPIPS_hand": r"LPIPS$_{\text{hand}}$", "σ": r"$\sigma$", "↓": r"$\downarrow$", "↑": r"$\uparrow$",
    "≥": r"$\geq$", "×": r"$\times$",
}


def latex_escape(text: str) -> str:
    """Escape LaTeX specials of plain text (keeping ``$...$`` math) and typeset the few
    symbols the tables use (LPIPS_hand, σ, arrows)."""
    for plain, tex in _LATEX_SYMBOLS.items():
        text = text.replace(plain, tex)
    parts = re.split(r"(\$[^$]*\$)", text)
    out = []
    for p in parts:
        if p.startswith("$") and p.endswith("$") and len(p) > 1:
            out.append(p)
        else:
            out.append("".join(_LATEX_ESCAPE.get(ch, ch) for ch in p).replace("−", "$-$").replace("±", r"$\pm$"))
    return "".join(out)


def _tex_cell(c: Cell) -> str:
    t = latex_escape(c.text) if c.text != "–" else "--"
    t = rf"\textbf{{{t}}}" if c.bold and t else t
    return rf"\multicolumn{{{c.span}}}{{c}}{{{t}}}" if c.span > 1 else t


def to_latex(t: Table) -> str:
    n = len(t.columns)
    lines = [r"\begin{table}[h]", r"\centering", rf"\caption{{{latex_escape(t.caption)}}}",
             rf"\label{{{t.label}}}", r"\footnotesize", r"\begin{tabular}{l" + "c" * (n - 1) + "}",
             r"\toprule"]
    if t.groups:
        cells, rules, i = [""], [], 2
        for label, span in t.groups:
            cells.append(rf"\multicolumn{{{span}}}{{c}}{{{latex_escape(label)}}}" if span > 1 else latex_escape(label))
            if label:
                rules.append(rf"\cmidrule(lr){{{i}-{i + span - 1}}}")
            i += span
        lines += [" & ".join(cells) + r" \\", "".join(rules)]
    lines.append(" & ".join(latex_escape(c) for c in t.columns) + r" \\")
    for section in t.sections:
        lines.append(r"\midrule")
        lines += [" & ".join(_tex_cell(c) for c in row) + r" \\" for row in section]
    lines += [r"\bottomrule", r"\end{tabular}"]
    if t.notes:
        lines.append(r"\par\smallskip\raggedright\scriptsize " + r" \\ ".join(latex_escape(x) for x in t.notes))
    lines.append(r"\end{table}")
    return "\n".join(lines) + "\n"
