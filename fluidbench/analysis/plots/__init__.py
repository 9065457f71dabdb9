"""Figures of a result set (docs/cli.md `fluidbench plot DIR`): rates, metrics, anytime curves, arm frames, C-space.

Every function writes PNG and PDF (``formats``) with deterministic names and returns the files it wrote. Summary
figures are made per *group* (a family, or a problem); per-query figures for chosen queries:

- :func:`plot_rates` -> ``rates``: success and valid rate per group and preset (Wilson 95 % intervals), a panel per
  group.
- :func:`plot_metrics` -> ``metrics-<group>``: box plots per preset of solve time (s, log; valid runs), path length and
  simplified path length (rad), smoothness and minimum clearance (m), pooled over the group's queries and runs.
- :func:`plot_cost_vs_time` -> ``cost-vs-time-<group>`` (cost relative to the best found on each query, queries
  pooled) or ``cost-vs-time-<problem>-<query>``: best cost against time (s) for presets that record progress, median
  and interquartile band over runs on a common time grid (as OMPL's Benchmark / Planner Arena do), first solutions as
  points, and the fraction of runs holding a solution.
- :func:`plot_paths` -> ``paths-<problem>-<query>`` (kind ``arm-frames``): one arm-frame panel per preset (its first
  solved run).
- :func:`plot_cspace` -> ``cspace-<problem>-<query>``: the 3-D C-space, C-obstacle boundary on a grid (exact planar
  geometry, which the FCL scene is tested against), optional S-space model surfaces and each preset's path.
- :func:`plot_all` reads a result directory and writes the chosen kinds into ``DIR/figures``.

Names in file names are reduced to ``[A-Za-z0-9._-]``. Preset colours and markers: :mod:`fluidbench.analysis.style`
(fixed by the sorted preset list; no pyplot, no backend switch).

A package along the figures' seams: ``layout`` (formats, saving, file names, the stored columns read back, panel
grids), ``summary`` (rates, metrics), ``cost`` (cost against time), ``workspace`` (obstacles, arm frames),
``cspace`` (the C-space figure), ``folder`` (``plot_all``); every name is importable from here.
"""

from __future__ import annotations

from matplotlib.figure import Figure  # noqa: F401 - plots.Figure, as when plots was one module

from fluidbench.analysis.plots.cost import _best_cost_on_grid  # noqa: F401 - the tests reach it here
from fluidbench.analysis.plots.cost import cost_vs_time_figure, first_solutions, plot_cost_vs_time, relative_costs
from fluidbench.analysis.plots.cspace import CSpaceGrid, cspace_figure, cspace_grid, plot_cspace
from fluidbench.analysis.plots.folder import KINDS, plot_all, select_queries
from fluidbench.analysis.plots.layout import _progress  # noqa: F401 - the tests reach it here
from fluidbench.analysis.plots.layout import FORMATS, GROUPINGS, save_figure
from fluidbench.analysis.plots.summary import METRICS, metrics_figure, plot_metrics, plot_rates, rates_figure
from fluidbench.analysis.plots.workspace import _first_solved_paths  # noqa: F401 - the tests reach it here
from fluidbench.analysis.plots.workspace import draw_obstacles, frame_axes, paths_figure, plot_arm_frames, plot_paths
from fluidbench.analysis.style import preset_colors

__all__ = [
    "FORMATS",
    "GROUPINGS",
    "KINDS",
    "METRICS",
    "CSpaceGrid",
    "cost_vs_time_figure",
    "cspace_figure",
    "cspace_grid",
    "draw_obstacles",
    "first_solutions",
    "frame_axes",
    "metrics_figure",
    "paths_figure",
    "plot_all",
    "plot_arm_frames",
    "plot_cost_vs_time",
    "plot_cspace",
    "plot_metrics",
    "plot_paths",
    "plot_rates",
    "preset_colors",
    "rates_figure",
    "relative_costs",
    "save_figure",
    "select_queries",
]
