"""The one table renderer (fluidbench.analysis.render): markdown (compact and padded), LaTeX and CSV, against tables
written out by hand and against pandas' own readers."""

from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd
import pytest

from fluidbench.analysis.render import decimals, fixed_text, latex_escape, md_cell, render_table


@pytest.fixture
def frame() -> pd.DataFrame:
    return pd.DataFrame({"preset": ["fluid", "rrt_connect", "prm"], "time (ms)": ["1.5", "2", "10"],
                         "note": ["a|b", "two\nlines", "50 %"]})


def test_compact_markdown_is_the_hand_written_table(frame):
    assert render_table(frame, "md", "lrl") == (
        "| preset | time (ms) | note |\n"
        "|:--|--:|:--|\n"
        "| fluid | 1.5 | a\\|b |\n"
        "| rrt_connect | 2 | two lines |\n"
        "| prm | 10 | 50 % |")


def test_one_letter_aligns_every_column_and_the_default_is_left(frame):
    assert render_table(frame, "md", "r").splitlines()[1] == "|--:|--:|--:|"
    assert render_table(frame, "md").splitlines()[1] == "|:--|:--|:--|"
    with pytest.raises(ValueError, match="one of l, r, c per column"):
        render_table(frame, "md", "lr")
    with pytest.raises(ValueError, match="one of l, r, c per column"):
        render_table(frame, "md", "lrx")


def test_padded_markdown_is_tabulates_pipe_table_with_text_kept_as_text():
    cells = pd.DataFrame({"k": ["a", "bb"], "v": ["1.50", "10"]})
    # disable_numparse: "1.50" stays as written (tabulate would print 1.5)
    assert render_table(cells, "md", "lr", padded=True) == (
        "| k   |    v |\n"
        "|:----|-----:|\n"
        "| a   | 1.50 |\n"
        "| bb  |   10 |")


def test_padded_markdown_with_a_float_format_formats_the_numbers():
    data = pd.DataFrame({"name": ["x"], "value": [1234.5678]})
    assert render_table(data, "md", padded=True, floatfmt=".4g") == data.to_markdown(index=False, floatfmt=".4g")
    assert "1235" in render_table(data, "md", padded=True, floatfmt=".4g")


def test_float_format_in_compact_tables_applies_to_floats_only():
    data = pd.DataFrame({"n": [3], "v": [math.pi]})
    assert render_table(data, "md", floatfmt=".3f").splitlines()[2] == "| 3 | 3.142 |"


def test_latex_escapes_groups_and_resizes():
    cells = pd.DataFrame({"preset": ["fluid", "rrt_connect", "prm"], "share": ["50 %", "1", "2"]})
    text = render_table(cells, "latex", "lr", groups=["a", "a", "b"], resize=True)
    assert text == (
        "% needs \\usepackage{booktabs,graphicx}; scaled to the width of the column or page it is put in\n"
        "\\resizebox{\\linewidth}{!}{%\n"
        "\\begin{tabular}{lr}\n\\toprule\npreset & share \\\\\n\\midrule\n"
        "fluid & 50 \\% \\\\\nrrt\\_connect & 1 \\\\\n\\midrule\nprm & 2 \\\\\n"
        "\\bottomrule\n\\end{tabular}}\n")


def test_latex_unescaped_and_with_its_own_column_types():
    cells = pd.DataFrame({"a": [r"\textbf{1}"], "b": ["x_y"]})
    text = render_table(cells, "latex", escape=False, latex_columns="p{2cm}p{3cm}")
    assert text == ("\\begin{tabular}{p{2cm}p{3cm}}\n\\toprule\na & b \\\\\n\\midrule\n\\textbf{1} & x_y \\\\\n"
                    "\\bottomrule\n\\end{tabular}\n")


def test_csv_is_the_full_precision_table():
    data = pd.DataFrame({"preset": ["fluid"], "time_s": [1 / 3]})
    back = pd.read_csv(io.StringIO(render_table(data, "csv")))
    assert back["time_s"].iloc[0] == 1 / 3
    assert render_table(data, "csv", "l", floatfmt=".1f") == data.to_csv(index=False)


def test_unknown_format_is_refused(frame):
    with pytest.raises(ValueError, match="unknown format 'html'; use md, latex or csv"):
        render_table(frame, "html")


def test_number_formats():
    assert [fixed_text(v) for v in (0.012345, 1.2345, 123.45, 0.0, math.nan)] == ["0.0123", "1.23", "123", "0", ""]
    assert fixed_text(0.5, 3) == "0.500"
    assert [decimals(v) for v in (1e-9, 0.05, 5.0, 5e4, np.nan)] == [6, 4, 2, 0, 0]  # 0.0500: 3 significant digits
    assert latex_escape("a_b & 5 % {x}") == r"a\_b \& 5 \% \{x\}"
    assert md_cell("a|b\nc") == "a\\|b c"
