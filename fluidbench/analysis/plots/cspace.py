"""The 3-D C-space of a 3-joint problem (``cspace-<problem>-<query>``): the C-obstacle on a grid (exact planar
geometry, which the FCL scene is tested against), the fluid planner's S-space model surfaces and the planners'
paths."""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from fluidbench.analysis.plots.layout import FORMATS, save_figure
from fluidbench.analysis.style import new_figure, preset_colors, styled, suptitle
from fluidbench.world.geometry import collides
from fluidbench.world.problem import Problem, Query

__all__ = ["CSpaceGrid", "cspace_figure", "cspace_grid", "plot_cspace"]

log = logging.getLogger(__name__)

_OBSTACLE_COLORS = ("dimgray", "sienna", "darkkhaki", "rosybrown", "slategray", "tan")  # not preset colours


@dataclass(frozen=True)
class CSpaceGrid:
    """A regular grid over the joint bounds: `axes[i]` the grid angles of joint i (rad); `label[i, j, k]` the index
    of the first obstacle the arm touches at (axes[0][i], axes[1][j], axes[2][k]), -1 where it is free."""

    axes: tuple[np.ndarray, ...]
    label: np.ndarray

    @property
    def invalid(self) -> np.ndarray:
        """Bool grid: the configuration collides (the C-obstacle)."""
        return self.label >= 0

    def points(self) -> np.ndarray:
        """All grid configurations, shape (n0, n1, ..., dof), rad."""
        return np.stack(np.meshgrid(*self.axes, indexing="ij"), axis=-1)

    def boundary(self) -> np.ndarray:
        """Invalid grid points with a free 6-neighbour (the C-obstacle's surface on the grid)."""
        inv = self.invalid
        edge = np.zeros_like(inv)
        for axis in range(inv.ndim):
            for shift in (1, -1):
                neighbour = np.roll(inv, shift, axis=axis)
                index = [slice(None)] * inv.ndim
                index[axis] = 0 if shift == 1 else -1  # no wrap-around neighbour at the bounds
                neighbour[tuple(index)] = True
                edge |= ~neighbour
        return inv & edge


def cspace_grid(problem: Problem, n: int = 40, chunk: int = 20_000) -> CSpaceGrid:
    """Label an n^dof grid over the bounds by obstacle (vectorised exact planar geometry, as FCL decides it)."""
    axes = tuple(np.linspace(lo, hi, n) for lo, hi in zip(problem.bounds.lower, problem.bounds.upper))
    q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, problem.dof)
    label = np.full(len(q), -1, dtype=int)
    for start in range(0, len(q), chunk):
        block = q[start:start + chunk]
        out = label[start:start + chunk]
        for i in reversed(range(len(problem.obstacles))):  # reversed: the first obstacle wins where they overlap
            out[collides(problem.arm, [problem.obstacles[i]], block)] = i
    return CSpaceGrid(axes=axes, label=label.reshape((n,) * problem.dof))


def _surface_points(m: object, dim: int, centre: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Points c + rho(u) u of one model's surface on a direction grid (rad): (rows, cols, 3), NaN outside bounds."""
    if dim == 3:
        polar, azim = np.meshgrid(np.linspace(0, np.pi, 13), np.linspace(0, 2 * np.pi, 25), indexing="ij")
        u = np.stack([np.sin(polar) * np.cos(azim), np.sin(polar) * np.sin(azim), np.cos(polar)], axis=-1)
        rho = np.array([[m.rho(d) for d in row] for row in u])
        pts = centre + np.where(rho[..., None] > 0, rho[..., None], np.nan) * u
    else:  # a disc in (theta_1, theta_2) extruded along theta_3: rings at 5 heights
        a = np.linspace(0, 2 * np.pi, 49)
        u = np.stack([np.cos(a), np.sin(a)], axis=-1)
        rho = np.array([m.rho(d) for d in u])
        ring = centre + np.where(rho[:, None] > 0, rho[:, None], np.nan) * u
        t3 = np.linspace(lower[2], upper[2], 5)
        pts = np.stack([np.broadcast_to(ring[None, :, 0], (len(t3), len(a))),
                        np.broadcast_to(ring[None, :, 1], (len(t3), len(a))),
                        np.broadcast_to(t3[:, None], (len(t3), len(a)))], axis=-1).copy()
    outside = np.any((pts < lower - 1e-9) | (pts > upper + 1e-9), axis=-1)
    pts[outside] = np.nan
    return pts


def _model_surfaces(problem: Problem, models: object) -> tuple[list[np.ndarray], str]:
    """Surface point grids of each S-space model of the problem, and a note saying what they are (or why none)."""
    if models is None:
        return [], ""
    from fluidbench.planning.fluid.obstacles import ModelNotApplicable, ObstacleModels, build_models

    if isinstance(models, ObstacleModels):
        built, kind = models, "given"
    else:
        kind = str(models)
        try:
            built = build_models(problem, kind)
        except ModelNotApplicable as error:
            return [], f"no {kind} S-space model: {error}"
    lower, upper = problem.bounds.lower, problem.bounds.upper
    surfaces = []
    try:
        for i in range(len(built)):
            dim = int(built.dims[i])
            if built.names[i] == "free space":
                continue
            pts = _surface_points(built.map(i), dim, built.rows[i, :dim], lower, upper)
            if np.isfinite(pts).any():
                surfaces.append(pts)
    except Exception as error:  # noqa: BLE001 - an overlay must not cost the figure; say why it is missing
        log.warning("problem %s: S-space model surfaces failed (%s: %s)", problem.name, type(error).__name__, error)
        return [], f"{kind} S-space models not drawn ({type(error).__name__})"
    return surfaces, f"{kind} S-space obstacle models ({len(surfaces)} surfaces)"


@functools.lru_cache(maxsize=8)
def _cached_surfaces(problem: Problem, kind: str | None) -> tuple[list[np.ndarray], str]:
    return _model_surfaces(problem, kind)


def plot_cspace(problem: Problem, paths_by_preset: Mapping[str, np.ndarray], out: Path, models: object = "exact",
                query: Query | None = None, grid: CSpaceGrid | None = None, n: int = 40,
                colors: Mapping[str, str] | None = None, formats: Sequence[str] = FORMATS) -> list[Path]:
    """:func:`cspace_figure` written to the file stem `out` (a .png / .pdf suffix is dropped); returns the files
    written, [] unless dof == 3."""
    if problem.dof != 3:
        log.info("problem %s has %d joints: no 3-D C-space figure", problem.name, problem.dof)
        return []
    out = Path(out)
    if out.suffix.lower() in (".png", ".pdf"):
        out = out.with_suffix("")
    return save_figure(cspace_figure(problem, paths_by_preset, models, query, grid, n, colors), out, formats)


@styled
def cspace_figure(problem: Problem, paths_by_preset: Mapping[str, np.ndarray], models: object = "exact",
                  query: Query | None = None, grid: CSpaceGrid | None = None, n: int = 40,
                  colors: Mapping[str, str] | None = None) -> Figure:
    """The 3-D C-space (rad) of a 3-joint problem in two panels with the same view and every preset's path as a
    line: left, the C-obstacle as the surface points of an n^3 grid (exact planar geometry, which agrees with FCL;
    one colour per obstacle); right, the S-space model surfaces as wireframes (`models` "exact" | "paper" | an
    ObstacleModels; None, or a scene the model does not apply to: the grid again from another side, with a note).
    The legend is below the panels."""
    grid = grid if grid is not None else cspace_grid(problem, n)
    boundary = grid.boundary()
    points = grid.points()
    if models is None or isinstance(models, str):
        surfaces, note = _cached_surfaces(problem, models)
    else:
        surfaces, note = _model_surfaces(problem, models)
    colors = dict(colors) if colors is not None else preset_colors(paths_by_preset)
    lower, upper = problem.bounds.lower, problem.bounds.upper
    fig = new_figure(7.2, 4.2 + 0.13 * math.ceil((len(paths_by_preset) + len(problem.obstacles) + 3) / 3))
    handles: list[Line2D] = []
    panels = [("grid", (24, -58)), ("models" if surfaces else "grid", (24, -58) if surfaces else (20, 32))]
    for k, (content, (elev, azim)) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d", computed_zorder=False)
        if content == "grid":
            for i in range(len(problem.obstacles)):
                sel = boundary & (grid.label == i)
                if not sel.any():
                    continue
                p = points[sel]
                color = _OBSTACLE_COLORS[i % len(_OBSTACLE_COLORS)]
                ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=5, color=color, alpha=0.45, rasterized=True,
                           linewidths=0, depthshade=False)
                if k == 0:
                    kind = type(problem.obstacles[i]).__name__.lower()
                    handles.append(Line2D([], [], ls="", marker="o", color=color, alpha=0.6,
                                          label=f"C-obstacle of {kind} {i}"))
            ax.set_title(f"C-obstacle surface on a {grid.label.shape[0]}^3 grid (collision = FCL's)")
        else:
            for pts in surfaces:
                ax.plot_wireframe(pts[..., 0], pts[..., 1], pts[..., 2], color="tab:purple", lw=0.4, alpha=0.45,
                                  rstride=1, cstride=2 if pts.shape[0] > 5 else 4)
            handles.append(Line2D([], [], color="tab:purple", lw=0.8, label=note))
            ax.set_title(note)
        for preset in sorted(paths_by_preset):
            path = np.asarray(paths_by_preset[preset], dtype=float)
            if path.ndim != 2 or path.shape[1] != 3 or not len(path):
                continue
            ax.plot(path[:, 0], path[:, 1], path[:, 2], color=colors.get(preset, "k"), lw=1.6)
            if k == 0:
                handles.append(Line2D([], [], color=colors.get(preset, "k"), lw=1.6, label=f"path: {preset}"))
        ends = (query.start, query.goal) if query is not None else None
        if ends is None and paths_by_preset:
            first = np.asarray(paths_by_preset[sorted(paths_by_preset)[0]], dtype=float)
            ends = (first[0], first[-1]) if first.ndim == 2 and len(first) else None
        if ends is not None:
            ax.scatter(*np.asarray(ends[0])[:, None], s=50, color="tab:green", marker="o", depthshade=False)
            ax.scatter(*np.asarray(ends[1])[:, None], s=90, color="tab:red", marker="*", depthshade=False)
            if k == 0:
                handles += [Line2D([], [], ls="", marker="o", color="tab:green", label="start"),
                            Line2D([], [], ls="", marker="*", ms=10, color="tab:red", label="goal")]
        ax.set_xlim(lower[0], upper[0])
        ax.set_ylim(lower[1], upper[1])
        ax.set_zlim(lower[2], upper[2])
        ax.set_xlabel("θ1 (rad)")
        ax.set_ylabel("θ2 (rad)")
        ax.set_zlabel("θ3 (rad)")
        ax.view_init(elev=elev, azim=azim)
        ax.set_box_aspect((1, 1, 1), zoom=0.85)
    if not surfaces and note:
        handles.append(Line2D([], [], ls="", label=note))
    title = f"{problem.name}" + (f" / {query.name}" if query is not None else "") + \
        ": C-space of absolute link angles and the planners' paths"
    suptitle(fig, title)
    fig.legend(handles=handles, loc="outside lower center", ncol=min(3, max(1, len(handles))))
    return fig
