"""One table renderer for every report of fluidbench: a frame of cells as markdown, LaTeX (booktabs) or CSV.

The report, claims, episode, tier / links, DoF, scaling, paper, resolution and bench tables each build their cells
(numbers formatted, best values marked) and hand them to :func:`render_table`; the number formats the cells are
written in live here too (:func:`fixed_text`, and :func:`fluidbench.analysis.stats.number_text` for 3 significant
digits). Nothing here reads a result folder.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["FORMATS", "LATEX_RESIZE", "decimals", "fixed_text", "latex_escape", "md_cell", "render_table"]

FORMATS: tuple[str, ...] = ("md", "latex", "csv")
"""The formats of :func:`render_table`."""
ALIGNMENTS = {"l": (":--", "left"), "r": ("--:", "right"), "c": (":-:", "center")}
"""Alignment letter -> (the compact markdown rule, tabulate's colalign name); the letter is LaTeX's column type."""
LATEX_RESIZE = "% needs \\usepackage{booktabs,graphicx}; scaled to the width of the column or page it is put in"
"""The comment line above a tabular scaled to the line width (``resize``)."""

_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "_": r"\_", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                  "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}


# ------------------------------------------------------------------------------------------------ cells
def latex_escape(text: str) -> str:
    """Escape LaTeX's special characters (underscores included)."""
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)


def md_cell(text: Any) -> str:
    """A value as one markdown table cell: pipes escaped, line breaks as spaces."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def decimals(v: float) -> int:
    """Decimals that give v 3 significant digits (none from 100 up), at most 6; 0 for 0 and NaN."""
    if not np.isfinite(v) or v == 0:
        return 0
    return int(min(6, max(0, 2 - math.floor(math.log10(abs(v))))))


def fixed_text(v: float, places: int | None = None) -> str:
    """v with 3 significant digits (:func:`decimals`, or the given decimal places), never an exponent; '' for NaN
    (the caller picks a placeholder)."""
    if not np.isfinite(v):
        return ""
    d = decimals(v) if places is None else places
    text = f"{v:.{d}f}"
    return "0" if float(text) == 0 and d == 0 else text


def _text(value: Any, floatfmt: str | None) -> str:
    if floatfmt is not None and isinstance(value, (float, np.floating)):
        return format(value, floatfmt)
    return str(value)


def _align(align: str | None, n: int) -> str:
    """One alignment letter per column: ``align`` itself, one letter for every column, or (None) left."""
    letters = "l" * n if align is None else align * n if len(align) == 1 else align
    if len(letters) != n or set(letters) - set(ALIGNMENTS):
        raise ValueError(f"alignment {align!r}: give one of l, r, c per column ({n} columns)")
    return letters


# ------------------------------------------------------------------------------------------------ tables
def render_table(frame: pd.DataFrame, fmt: str, align: str | None = None, *, floatfmt: str | None = None,
                 padded: bool = False, escape: bool = True, groups: Sequence[Any] | None = None,
                 resize: bool = False, latex_columns: str | None = None) -> str:
    """``frame`` (its columns the headers, its rows the cells) as text in ``fmt``.

    csv: ``frame.to_csv(index=False)``, every value at full precision (the other options do not apply).
    md: a pipe table. Compact (the default): ``| a | b |`` lines under a ``|:--|--:|`` rule, cells through
    :func:`md_cell`; ``padded``: tabulate's pipe table (``DataFrame.to_markdown``), columns padded to their width.
    latex: a booktabs tabular (\\toprule, header, \\midrule, rows, \\bottomrule), one more \\midrule wherever
    ``groups`` (one value per row) changes; ``resize`` scales it to \\linewidth in a \\resizebox (needs graphicx);
    ``escape=False`` for headers and cells that are LaTeX already (bold marks); ``latex_columns`` replaces the column
    types that ``align`` gives (e.g. p{3cm} widths). A LaTeX table ends in a newline, markdown does not.

    align: one letter per column, l / r / c (or one letter for all; default left; padded md without it:
    tabulate's own, numbers right). floatfmt: how float cells are written (a format spec); None: cells are shown
    as their text, which is how callers that formatted their numbers pass them (padded md then reads no text as a
    number). ValueError for another format.
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; use md, latex or csv")
    if fmt == "csv":
        return frame.to_csv(index=False)
    headers = [str(c) for c in frame.columns]
    if fmt == "md" and padded:
        options: dict[str, Any] = {"colalign": [ALIGNMENTS[a][1] for a in _align(align, len(headers))]} \
            if align is not None else {}
        if floatfmt is None:
            options["disable_numparse"] = True
        else:
            options["floatfmt"] = floatfmt
        return frame.to_markdown(index=False, **options)
    letters = _align(align, len(headers))
    rows = [[_text(v, floatfmt) for v in row] for row in frame.itertuples(index=False, name=None)]
    if fmt == "md":
        lines = ["| " + " | ".join(md_cell(h) for h in headers) + " |",
                 "|" + "|".join(ALIGNMENTS[a][0] for a in letters) + "|"]
        lines += ["| " + " | ".join(md_cell(c) for c in row) + " |" for row in rows]
        return "\n".join(lines)
    tex = latex_escape if escape else str
    lines = [LATEX_RESIZE, r"\resizebox{\linewidth}{!}{%"] if resize else []
    lines += [r"\begin{tabular}{" + (latex_columns or letters) + "}", r"\toprule",
              " & ".join(tex(h) for h in headers) + r" \\", r"\midrule"]
    for pos, row in enumerate(rows):
        if groups is not None and pos and groups[pos] != groups[pos - 1]:
            lines.append(r"\midrule")
        lines.append(" & ".join(tex(c) for c in row) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}" + ("}" if resize else "")]
    return "\n".join(lines) + "\n"
