"""The one figure style of fluidbench (docs/cli.md `fluidbench plot`): preset colours and markers, fonts readable at a
paper's column width, panel grids no wider than 3:1, legends outside the axes, clean log axes.

Figures are ``matplotlib.figure.Figure`` objects on an Agg canvas of their own: nothing here (or in the modules that
draw with it) imports pyplot or selects a backend, so a notebook's backend is left alone.

Preset styles are fixed by the sorted preset names: baseline presets take PALETTE colours and MARKERS in turn
(24 colours, 5 markers: every (colour, marker) pair differs for up to 120 presets, and neighbours in name order
differ in both); fluid presets (names starting with ``fluid``) take black and grey first, markers of their own
(FLUID_MARKERS, never a baseline's) and a larger size, drawn on top.
"""

from __future__ import annotations

import functools
import math
import textwrap
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import ParamSpec, TypeVar

import matplotlib
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

__all__ = [
    "FLUID_MARKERS",
    "MARKERS",
    "MAX_ASPECT",
    "PAGE_WIDTH_IN",
    "PALETTE",
    "PresetStyle",
    "RC",
    "is_fluid",
    "log_axis",
    "new_figure",
    "panel_grid",
    "preset_colors",
    "preset_styles",
    "styled",
    "suptitle",
]

PALETTE: tuple[str, ...] = (
    # tab10 without its grey, then the darkest of tab20b, then tab20's light shades (no grey: obstacles are grey)
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf",
    "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#ce6dbd",
    "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94", "#f7b6d2", "#dbdb8d", "#9edae5",
)
MARKERS: tuple[str, ...] = ("o", "s", "^", "D", "v")
FLUID_COLORS: tuple[str, ...] = ("#000000", "#707070")
FLUID_MARKERS: tuple[str, ...] = ("*", "P", "X")
MAX_ASPECT = 3.0
"""No figure is wider than MAX_ASPECT times its height."""
PAGE_WIDTH_IN = 7.0
"""A two-column paper's text width, inches: summary figures are drawn about this wide, so fonts print at size."""
RC: dict[str, object] = {
    "font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8, "xtick.labelsize": 7, "ytick.labelsize": 7,
    "legend.fontsize": 7, "legend.title_fontsize": 7, "figure.titlesize": 9, "legend.frameon": False,
    "lines.linewidth": 1.2, "lines.markersize": 4, "savefig.dpi": 200,
    "figure.constrained_layout.h_pad": 0.05,
    "figure.constrained_layout.w_pad": 0.03,
}
"""rcParams of every figure (fonts in points, for a figure printed at its size)."""

P = ParamSpec("P")
R = TypeVar("R")


@dataclass(frozen=True)
class PresetStyle:
    """How one preset is drawn: colour, marker, whether it is a fluid preset (larger, on top)."""

    color: str
    marker: str
    fluid: bool = False

    @property
    def size(self) -> float:
        """Marker size, points."""
        return 7.0 if self.fluid else 4.5

    @property
    def zorder(self) -> float:
        """Fluid presets are drawn over the baselines."""
        return 4.0 if self.fluid else 3.0


def is_fluid(preset: str) -> bool:
    """A fluid preset (fluid, fluid_paper, fluid@..., any name starting with ``fluid``)."""
    return str(preset).startswith("fluid")


def preset_styles(presets: Iterable[str]) -> dict[str, PresetStyle]:
    """Each distinct preset's style, fixed by the sorted names (see the module docstring)."""
    names = sorted({str(p) for p in presets})
    fluid = [n for n in names if is_fluid(n)]
    others = [n for n in names if not is_fluid(n)]
    colors = FLUID_COLORS + PALETTE
    styles = {n: PresetStyle(colors[j % len(colors)], FLUID_MARKERS[j % len(FLUID_MARKERS)], True)
              for j, n in enumerate(fluid)}
    styles.update({n: PresetStyle(PALETTE[i % len(PALETTE)], MARKERS[i % len(MARKERS)]) for i, n in enumerate(others)})
    return styles


def preset_colors(presets: Iterable[str]) -> dict[str, str]:
    """Each distinct preset's colour (hex), as :func:`preset_styles`."""
    return {name: style.color for name, style in preset_styles(presets).items()}


def styled(function: Callable[P, R]) -> Callable[P, R]:
    """Run a figure-drawing function under RC (fonts are fixed when artists are made)."""
    @functools.wraps(function)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with matplotlib.rc_context(RC):
            return function(*args, **kwargs)
    return wrapper


def new_figure(width_in: float, height_in: float, layout: str | None = "constrained") -> Figure:
    """A figure of the given size (inches) on its own Agg canvas (no pyplot), laid out by constrained layout."""
    fig = Figure(figsize=(width_in, height_in), layout=layout)
    FigureCanvasAgg(fig)
    return fig


def suptitle(fig: Figure, text: str) -> None:
    """A figure title wrapped to the figure's width (constrained layout keeps it clear of the panels)."""
    chars = max(30, int(fig.get_figwidth() * 72 / (0.55 * float(RC["figure.titlesize"]))))
    fig.suptitle("\n".join(textwrap.fill(line, chars) for line in text.splitlines()))


def panel_grid(count: int, panel_in: tuple[float, float], extra_in: tuple[float, float] = (0.0, 0.0),
               target: float = 1.5, max_width_in: float | None = None) -> tuple[int, int, tuple[float, float]]:
    """(rows, columns, figure size in inches) of a grid of `count` panels of `panel_in` (w, h) inches each, plus
    `extra_in` (labels, legend): the column count whose figure aspect is nearest `target` and at most MAX_ASPECT
    (and at least 1 / MAX_ASPECT when some count allows it), among those at most `max_width_in` wide if any is."""
    count = max(1, int(count))
    (pw, ph), (ew, eh) = panel_in, extra_in

    def size(cols: int) -> tuple[float, float]:
        return cols * pw + ew, math.ceil(count / cols) * ph + eh

    def cost(cols: int) -> tuple[bool, float]:
        w, h = size(cols)
        return not (1.0 / MAX_ASPECT <= w / h <= MAX_ASPECT), abs(math.log(w / h / target))

    fitting = [c for c in range(1, count + 1) if max_width_in is None or size(c)[0] <= max_width_in]
    cols = min(fitting or range(1, count + 1), key=cost)
    return math.ceil(count / cols), cols, size(cols)


def _tick_text(value: float, _pos: object = None) -> str:
    """A log-axis tick label: 0.001, 0.02, 1, 300, 1e+04."""
    return f"{value:g}"


def log_axis(ax: Axes, which: str = "y") -> None:
    """Put ax's x or y axis on a log scale with one label per major tick and unlabelled minor ticks: decades over
    2.5 decades of view, 1-2-5 below, 1-1.5-2-3-5-7 under one decade (call after the data is drawn)."""
    axis = ax.yaxis if which == "y" else ax.xaxis
    (ax.set_yscale if which == "y" else ax.set_xscale)("log")
    lo, hi = sorted(ax.get_ylim() if which == "y" else ax.get_xlim())
    decades = math.log10(hi / lo) if lo > 0 and hi > lo else 1.0
    subs: Sequence[float] = (1.0,) if decades > 2.5 else (1.0, 2.0, 5.0) if decades > 0.9 else (
        1.0, 1.5, 2.0, 3.0, 5.0, 7.0)
    axis.set_major_locator(LogLocator(base=10.0, subs=subs))
    axis.set_major_formatter(FuncFormatter(_tick_text))
    axis.set_minor_locator(LogLocator(base=10.0, subs=tuple(range(2, 10))))
    axis.set_minor_formatter(NullFormatter())
