"""Turning a Scene into S-space obstacle models: the paper's wall maps (eqs. 8-10) and the exact radial wall maps.

A wall's C-obstacle is a union over joints (docs/design.md, "The fluid planner"): joint j (the end of link j) is
beyond the wall when sum_{i<=j} l_i cos(theta_i - beta) >= k', beta = the direction from the base towards the wall and
k' = k - width/2 - margin the wall's distance from the base, inflated so the FCL-checked link rectangles keep clear.
Joint j's set lives in (theta_1..theta_j) and is extruded along the other angles: for a 3R arm the tip gives the 3-D
set (the paper's "link 3" ellipsoid), joint 2 the column in (theta_1, theta_2). Each set is star-shaped about
c = (beta, ..., beta) and repeats every 2 pi, so every periodic image whose ball meets the joint bounds gets a model.
Boxes are synthesised on a grid (fluid.synthesis). Joint limits can be modelled as planes (maps.PLANE).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

from fluidbench.planning.fluid import maps
from fluidbench.planning.fluid.synthesis import SynthesisNotApplicable, obstacle_models, unit_directions
from fluidbench.world.problem import Problem
from fluidbench.world.scene import Box, Obstacle, Wall

MODEL_KINDS = ("exact", "paper")


class ModelNotApplicable(ValueError):
    """The scene has an obstacle the chosen S-space model cannot represent (reported as INFEASIBLE)."""


class SetWrapsAround(ModelNotApplicable):
    """A wall's joint set reaches around an axis (rho has no root in (0, pi)): not star-shaped about its centre."""


@dataclass(frozen=True)
class ObstacleModels:
    """The S-space obstacle models of one problem, as arrays the integration kernel reads.

    kinds: (m,) map kind per model (maps.FREE / ELLIPSOID / RADIAL_WALL / STAR_TABLE); rows: (m, maps.ROW) map
    parameters; dims: (m,) the number of leading joint angles the model lives in (2 or 3); names: what each model
    is; table: the (T, 4) hull samples of the synthesised STAR_TABLE models (one dummy row if none).
    """

    kinds: np.ndarray
    rows: np.ndarray
    dims: np.ndarray
    names: tuple[str, ...]
    table: np.ndarray

    def __len__(self) -> int:
        return len(self.names)

    def map(self, i: int) -> maps.ModelMap:
        """The map of model i."""
        return maps.ModelMap(int(self.kinds[i]), self.rows[i], int(self.dims[i]), self.table)


RHO_MAX_SAMPLES = {2: 32, 3: 64}  # directions sampled for max rho (then refined: RHO_MAX_STARTS x RHO_MAX_ITERS)
RHO_MAX_STARTS = 8
RHO_MAX_ITERS = 60


def _padded_directions(dim: int) -> np.ndarray:
    out = np.zeros((RHO_MAX_SAMPLES[dim], 3))
    out[:, :dim] = unit_directions(dim, RHO_MAX_SAMPLES[dim])
    return out


_DIRECTIONS = {dim: _padded_directions(dim) for dim in (2, 3)}


@functools.lru_cache(maxsize=256)
def _max_rho(links: tuple[float, ...], k: float, dim: int) -> float | None:
    """max rho of a wall joint set (rad: samples refined by gradient ascent), None if the set wraps around an axis;
    cached by its exact arguments (a wall sliding along its line or turning about the base keeps k; the paper's two
    walls share it), so a moving scene does not recompute it when it cannot have changed."""
    arr = np.asarray(links, dtype=float)
    if maps.wall_wraps(arr, k):
        return None
    padded = np.zeros(3)
    padded[:dim] = arr
    return float(maps.wall_rho_max(_DIRECTIONS[dim], padded, k, dim, RHO_MAX_STARTS, RHO_MAX_ITERS))


def clear_model_cache() -> None:
    """Forget the cached radius bounds (FluidPlanner.setup calls it: a setup, and the episode that follows it, never
    profits from another problem's or another run's work)."""
    _max_rho.cache_clear()


def _exact_row(links: np.ndarray, k: float, dim: int, shell_rad: float, label: str) -> tuple[np.ndarray, float]:
    """Params row (without centre) of the exact radial map, and its largest radius R = max rho (rad)."""
    row = np.zeros(maps.ROW)
    row[3 : 3 + dim] = links
    row[6] = k
    max_rho = _max_rho(tuple(float(l) for l in links), float(k), dim)
    if max_rho is None:
        raise SetWrapsAround(f"{label}: the set wraps around an axis (rho has no root in (0, pi))")
    big_r = max_rho + 1e-3  # R >= max rho keeps h' >= 1 (one-to-one map), plus 1e-3 rad
    row[7] = big_r
    row[8] = big_r + shell_rad
    return row, big_r


def _paper_row(links: np.ndarray, k: float, dim: int, label: str) -> tuple[np.ndarray, float]:
    """Params row of the paper's ellipsoid / elliptic column (eqs. 8 and 10, scaling map eq. 9 with R = 1)."""
    total = float(links.sum())
    args = np.array([(k - (total - links[i])) / links[i] for i in range(dim)])
    if np.any(np.abs(args) > 1.0):
        raise ModelNotApplicable(f"{label}: the paper's acos argument {args.round(3).tolist()} leaves [-1, 1]")
    row = np.zeros(maps.ROW)
    radii = np.arccos(args)
    row[3 : 3 + dim] = radii
    row[7] = 1.0
    return row, float(radii.max())


_SHIFTS = {dim: np.array(list(itertools.product(range(-2, 3), repeat=dim)), dtype=float) for dim in (1, 2, 3)}


def _images(center: float, radius: float, lower: np.ndarray, upper: np.ndarray) -> list[np.ndarray]:
    """Periodic images c + 2 pi m of the centre (beta, ..., beta) whose ball of `radius` meets the bounds box."""
    dim = len(lower)
    centres = center + 2.0 * np.pi * _SHIFTS[dim]
    gap = np.maximum(0.0, np.maximum(lower - centres, centres - upper))
    return list(centres[np.sqrt((gap * gap).sum(axis=1)) < radius])


def _wall_models(problem: Problem, wall: Wall, index: int, kind: str, margin_m: float,
                 shell_rad: float) -> list[tuple[int, np.ndarray, int, str]]:
    """(map kind, params row, dim, name) of every joint set of one wall, with its periodic images."""
    arm = problem.arm
    links = np.asarray(arm.links)
    out = []
    k = wall.offset - arm.width / 2.0 - margin_m
    if k <= 0.0:
        raise ModelNotApplicable(f"obstacles[{index}]: the base is within {arm.width / 2 + margin_m} m of the wall")
    for joint in range(1, arm.dof + 1):
        reach = float(links[:joint].sum())
        if reach <= k:
            continue
        label = f"wall[{index}] joint {joint}"
        if joint == 1:
            raise ModelNotApplicable(f"{label}: link 1 can reach the wall (an interval of theta_1, not a ball)")
        if kind == "exact":
            row, radius = _exact_row(links[:joint], k, joint, shell_rad, label)
            code = maps.RADIAL_WALL
        else:
            row, radius = _paper_row(links[:joint], k, joint, label)
            code = maps.ELLIPSOID
        lower, upper = problem.bounds.lower[:joint], problem.bounds.upper[:joint]
        for c in _images(wall.beta, radius, lower, upper):
            image = row.copy()
            image[:joint] = c
            out.append((code, image, joint, f"{label} {kind} model at {np.round(c, 3).tolist()}"))
    return out


def build_models(problem: Problem, kind: str = "exact", margin_m: float = 0.005, shell_rad: float = 1.0,
                 joint_limits: bool = False) -> ObstacleModels:
    """S-space models for every obstacle of the problem (and, with joint_limits, a plane model per joint-limit
    face); raises ModelNotApplicable where none exists."""
    if kind not in MODEL_KINDS:
        raise ValueError(f"model must be one of {MODEL_KINDS}, not {kind!r}")
    arm = problem.arm
    dof = arm.dof
    if dof not in (2, 3):
        raise ModelNotApplicable(f"fluid flows exist in 2-D and 3-D only; this arm has {dof} joints")
    if any(problem.bounds.wrap):
        raise ModelNotApplicable("continuous (wrap) joints are not supported by the fluid planner's models")
    kinds, rows, dims, names, tables = [], [], [], [], [np.zeros((1, 4))]

    def synthesise(obstacle: Obstacle, index: int) -> None:
        try:
            synthesised = obstacle_models(arm, obstacle, index, problem.bounds.lower, problem.bounds.upper,
                                          margin_m, shell_rad)
        except SynthesisNotApplicable as error:
            raise ModelNotApplicable(str(error)) from None
        for model in synthesised:
            row = model.row.copy()
            row[3] = sum(len(t) for t in tables)  # first row of this model in the shared table
            tables.append(model.table)
            kinds.append(maps.STAR_TABLE)
            rows.append(row)
            dims.append(model.dim)
            names.append(model.name)

    for w_index, obstacle in enumerate(problem.obstacles):
        if isinstance(obstacle, Box):
            if kind == "paper":
                raise ModelNotApplicable(f"obstacles[{w_index}] is a box: the paper has no box model")
            synthesise(obstacle, w_index)
            continue
        assert isinstance(obstacle, Wall)
        try:
            exact = _wall_models(problem, obstacle, w_index, kind, margin_m, shell_rad)
        except SetWrapsAround:
            if kind != "exact":
                raise
            synthesise(obstacle, w_index)  # no ball model: star-shaped pieces on a grid instead
            continue
        for code, image, joint, name in exact:
            kinds.append(code)
            rows.append(image)
            dims.append(joint)
            names.append(name)
    if joint_limits:
        for axis in range(dof):
            for sign, value in ((1.0, problem.bounds.lower[axis]), (-1.0, problem.bounds.upper[axis])):
                row = np.zeros(maps.ROW)
                row[3], row[4], row[5] = axis, sign, value
                kinds.append(maps.PLANE)
                rows.append(row)
                dims.append(dof)
                names.append(f"joint {axis + 1} {'lower' if sign > 0 else 'upper'} limit {value:.4g} rad")
    if not names:  # free space: the identity map, plain source-sink flow
        kinds, rows, dims, names = [maps.FREE], [np.zeros(maps.ROW)], [dof], ["free space"]
    return ObstacleModels(
        kinds=np.asarray(kinds, dtype=np.int64),
        rows=np.asarray(rows, dtype=float),
        dims=np.asarray(dims, dtype=np.int64),
        names=tuple(names),
        table=np.ascontiguousarray(np.concatenate(tables), dtype=float),
    )
