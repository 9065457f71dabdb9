"""Turning a Scene into S-space obstacle models: the paper's wall maps (eqs. 8-10) and the exact radial wall maps.

A wall's C-obstacle is a union over joints (docs/design.md, "The fluid planner"): joint j (the end of link j) is
beyond the wall when sum_{i<=j} l_i cos(theta_i - beta) >= k', beta = the direction from the base towards the wall and
k' = k - width/2 - margin the wall's distance from the base, inflated so the FCL-checked link rectangles keep clear.
Joint j's set lives in (theta_1..theta_j) and is extruded along the other angles: for a 3R arm the tip gives the 3-D
set (the paper's "link 3" ellipsoid), joint 2 the column in (theta_1, theta_2). Each set is star-shaped about
c = (beta, ..., beta) and repeats every 2 pi, so every periodic image whose ball meets the joint bounds gets a model.
Boxes, disks, polygons (each convex piece of its decomposition), and walls no radial map applies to (a joint set that
wraps around an axis, or link 1 reaching the wall), get ray-cast models built from their pose (fluid.raycast: a SLAB
for link 1's interval of theta_1, RAY_LINK star pieces for links 2 and 3); `box_model="grid"` keeps the older grid
synthesis (fluid.synthesis) for comparison. Joint limits can be modelled as planes (maps.PLANE).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

from fluidbench.planning.fluid import maps, tables
from fluidbench.planning.fluid.raycast import obstacle_pieces
from fluidbench.planning.fluid.synthesis import SynthesisNotApplicable, obstacle_models, unit_directions
from fluidbench.world.problem import Problem
from fluidbench.world.scene import Obstacle, Wall

MODEL_KINDS = ("exact", "paper")
BOX_MODELS = ("ray", "grid")
WALL_RHO = ("newton", "table")


class ModelNotApplicable(ValueError):
    """The scene has an obstacle the chosen S-space model cannot represent (reported as INFEASIBLE)."""


class SetWrapsAround(ModelNotApplicable):
    """A wall's joint set reaches around an axis (rho has no root in (0, pi)): not star-shaped about its centre."""


class LinkOneReaches(ModelNotApplicable):
    """Link 1 reaches the obstacle: an interval of theta_1 (a slab across C-space), not a ball."""


@dataclass(frozen=True)
class ObstacleModels:
    """The S-space obstacle models of one problem, as arrays the integration kernel reads.

    kinds: (m,) map kind per model (the maps module's kinds); rows: (m, maps.ROW) map parameters; dims: (m,) the
    number of leading joint angles the model lives in (2 or 3); names: what each model is; table: the shared (T, 4)
    blocks the rows point into (WALL_TABLE radius tables, RAY_LINK piece parameters, STAR_TABLE hull samples; one
    dummy row first).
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


TABLE_CELLS = {2: (16, 32), 3: (12, 24)}  # cells per face axis tried in turn (fluid.tables) until the proved
TABLE_K_MAX_RAD = 1e-3  # inflation K is at most this, else no table (a set close to wrapping: its Newton solve)


@functools.lru_cache(maxsize=256)
def _wall_table(links: tuple[float, ...], k: float, dim: int) -> tuple[np.ndarray, float] | None:
    """The tabulated radius of a wall joint set (fluid.tables: its (T, 4) block, read-only, and R, rad), or None
    (TABLE_CELLS, TABLE_K_MAX_RAD); cached like :func:`_max_rho` (every image of a set, and every wall at the same
    distance, shares it)."""
    padded = np.zeros(3)
    padded[:dim] = links
    for cells in TABLE_CELLS[dim]:
        block = np.zeros((tables.block_rows(dim, cells), 4))
        big_r, inflation = tables.build(padded, float(k), dim, cells, block, 0)
        if big_r >= 0.0 and inflation <= TABLE_K_MAX_RAD:
            block.setflags(write=False)
            return block, float(big_r)
    return None


def clear_model_cache() -> None:
    """Forget the cached radius bounds and tables (FluidPlanner.setup calls it: a setup, and the episode that follows
    it, never profits from another problem's or another run's work)."""
    _max_rho.cache_clear()
    _wall_table.cache_clear()


def _table_row(links: np.ndarray, k: float, dim: int, shell_rad: float, label: str,
               blocks: _Blocks) -> tuple[np.ndarray, float, int]:
    """Params row (without centre), R (rad) and map kind of a wall joint set with a tabulated radius (WALL_TABLE,
    its table block in ``blocks``), or of the exact radial map (RADIAL_WALL) where no table bound holds."""
    if maps.wall_wraps(links, k):
        raise SetWrapsAround(f"{label}: the set wraps around an axis (rho has no root in (0, pi))")
    key = (tuple(float(l) for l in links), float(k), dim)
    found = _wall_table(*key)
    if found is None:
        row, big_r = _exact_row(links, k, dim, shell_rad, label)
        return row, big_r, maps.RADIAL_WALL
    block, table_r = found
    row = np.zeros(maps.ROW)
    row[3 : 3 + dim] = links
    row[6] = k
    big_r = table_r + 1e-3  # R >= every model radius keeps h' >= 1 (one-to-one map), plus 1e-3 rad as for the exact
    row[7] = big_r
    row[8] = big_r + shell_rad
    row[9] = blocks.shared(key, block)
    return row, big_r, maps.WALL_TABLE


class _Blocks:
    """The models' shared (T, 4) table being assembled: row 0 a dummy, then blocks in order; ``shared`` adds a block
    once per key (a wall table serves every image of its set) and returns its first row."""

    def __init__(self) -> None:
        self.blocks: list[np.ndarray] = [np.zeros((1, 4))]
        self.rows = 1
        self._firsts: dict[tuple, int] = {}

    def add(self, block: np.ndarray) -> int:
        first = self.rows
        self.blocks.append(block)
        self.rows += len(block)
        return first

    def shared(self, key: tuple, block: np.ndarray) -> int:
        if key not in self._firsts:
            self._firsts[key] = self.add(block)
        return self._firsts[key]

    def table(self) -> np.ndarray:
        return np.ascontiguousarray(np.concatenate(self.blocks), dtype=float)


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


def _wall_models(problem: Problem, wall: Wall, index: int, kind: str, margin_m: float, shell_rad: float,
                 wall_rho: str, blocks: _Blocks) -> list[tuple[int, np.ndarray, int, str]]:
    """(map kind, params row, dim, name) of every joint set of one wall, with its periodic images; wall_rho "table":
    the exact sets get tabulated radii (their table blocks into ``blocks``), "newton": the Newton solve."""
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
            raise LinkOneReaches(f"{label}: link 1 can reach the wall (an interval of theta_1, not a ball)")
        if kind == "exact" and wall_rho == "table":
            row, radius, code = _table_row(links[:joint], k, joint, shell_rad, label, blocks)
        elif kind == "exact":
            row, radius = _exact_row(links[:joint], k, joint, shell_rad, label)
            code = maps.RADIAL_WALL
        else:
            row, radius = _paper_row(links[:joint], k, joint, label)
            code = maps.ELLIPSOID
        lower, upper = problem.bounds.lower[:joint], problem.bounds.upper[:joint]
        for c in _images(wall.beta, radius, lower, upper):
            image = row.copy()
            image[:joint] = c
            out.append((code, image, joint, f"{label} {kind} model at {np.round(c, 3).tolist()}"
                        + (" (tabulated radius)" if code == maps.WALL_TABLE else "")))
    return out


def build_models(problem: Problem, kind: str = "exact", margin_m: float = 0.005, shell_rad: float = 1.0,
                 joint_limits: bool = False, box_model: str = "ray", wall_rho: str = "newton") -> ObstacleModels:
    """S-space models for every obstacle of the problem (and, with joint_limits, a plane model per joint-limit
    face); raises ModelNotApplicable where none exists. wall_rho (exact models): "newton" (maps.RADIAL_WALL) or
    "table" (maps.WALL_TABLE, fluid.tables)."""
    if kind not in MODEL_KINDS:
        raise ValueError(f"model must be one of {MODEL_KINDS}, not {kind!r}")
    if box_model not in BOX_MODELS:
        raise ValueError(f"box_model must be one of {BOX_MODELS}, not {box_model!r}")
    if wall_rho not in WALL_RHO:
        raise ValueError(f"wall_rho must be one of {WALL_RHO}, not {wall_rho!r}")
    arm = problem.arm
    dof = arm.dof
    if dof not in (2, 3):
        raise ModelNotApplicable(f"fluid flows exist in 2-D and 3-D only; this arm has {dof} joints")
    if any(problem.bounds.wrap):
        raise ModelNotApplicable("continuous (wrap) joints are not supported by the fluid planner's models")
    kinds, rows, dims, names = [], [], [], []
    blocks = _Blocks()

    def raycast(obstacle: Obstacle, index: int) -> None:
        slabs, pieces = obstacle_pieces(arm, obstacle, index, problem.bounds.lower, problem.bounds.upper, margin_m,
                                        shell_rad)
        for a, b in slabs:
            row = np.zeros(maps.ROW)
            row[3], row[5], row[6] = 0, a, b
            kinds.append(maps.SLAB)
            rows.append(row)
            dims.append(dof)
            names.append(f"{obstacle.TYPE}[{index}] link 1 slab [{a:.4g}, {b:.4g}] rad of theta_1")
        for piece in pieces:
            row = piece.row.copy()
            row[3] = blocks.add(piece.table)
            kinds.append(maps.RAY_LINK)
            rows.append(row)
            dims.append(piece.dim)
            names.append(piece.name)

    def synthesise(obstacle: Obstacle, index: int) -> None:
        if box_model == "ray":
            raycast(obstacle, index)
            return
        try:
            synthesised = obstacle_models(arm, obstacle, index, problem.bounds.lower, problem.bounds.upper,
                                          margin_m, shell_rad)
        except SynthesisNotApplicable as error:
            raise ModelNotApplicable(str(error)) from None
        for model in synthesised:
            row = model.row.copy()
            row[3] = blocks.add(model.table)  # first row of this model in the shared table
            kinds.append(maps.STAR_TABLE)
            rows.append(row)
            dims.append(model.dim)
            names.append(model.name)

    for w_index, obstacle in enumerate(problem.obstacles):
        if not isinstance(obstacle, Wall):  # boxes, disks, polygons (their convex pieces): ray-cast or grid models
            if kind == "paper":
                raise ModelNotApplicable(f"obstacles[{w_index}] is a {obstacle.TYPE}: the paper has no "
                                         f"{obstacle.TYPE} model")
            synthesise(obstacle, w_index)
            continue
        assert isinstance(obstacle, Wall)
        try:
            exact = _wall_models(problem, obstacle, w_index, kind, margin_m, shell_rad, wall_rho, blocks)
        except (SetWrapsAround, LinkOneReaches):
            if kind != "exact":
                raise
            synthesise(obstacle, w_index)  # no ball model: ray-cast (or grid) star pieces instead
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
        table=blocks.table(),
    )
