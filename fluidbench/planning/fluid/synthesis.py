"""S-space models synthesised on a C-space grid (beyond the paper; docs/design.md, item 8).

A link segment can cross a box with both of its ends outside, so a box's C-obstacle is computed on a grid; so is a
wall's when its exact radial model does not apply (a joint set that wraps around an axis). As for a
wall, the set is a union over links: link j's set depends on theta_1..theta_j only, so it is computed on a j-D grid
(j = 2: a column extruded along theta_3; j = 3: the part of link 3's set not already covered by link 2's).
1. Occupancy, conservatively: a grid cell (max-norm half width D/2) is occupied when the exact clearance of link j at
   its centre (fluidbench.world.geometry, tested against FCL) is below margin + reach_j D / 2 — every point of a link
   moves at most reach_j |d theta|_inf, so a cell marked free holds no configuration closer than the margin.
2. Connected components (scipy.ndimage.label, full connectivity), each with a reference point c = its deepest cell
   (largest distance to the component's boundary).
3. A star hull about c (a component far from star-shaped is split into pieces first, see star_pieces): for sampled directions u_k, h_k = the largest |x - c| + delta over boundary cells x whose
   ball of radius delta (the cell half diagonal) meets the cone of half angle alpha_0 about u_k (so every direction
   within alpha_0 of u_k is covered), plus the envelope's sag kappa (1 - cos alpha_0).
4. rho(u) = smooth upper envelope of the caps h_k - kappa (1 - u . u_k) (maps.STAR_TABLE, log-sum-exp), mapped by the
   same shell map as the exact wall sets.
Link 1 reaching a box makes an interval of theta_1 (a wall across C-space), which no ball models: "not applicable".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from fluidbench.planning.fluid import maps
from fluidbench.world.arm import PlanarArm
from fluidbench.world.geometry import link_frames, wall_clearance
from fluidbench.world.scene import Obstacle, Wall


class SynthesisNotApplicable(ValueError):
    """A box set no star-shaped model can represent."""


@dataclass(frozen=True)
class SynthesisOptions:
    """Grid and envelope settings: cells per axis (2-D and 3-D grids), hull directions, cap slope kappa (rad),
    log-sum-exp sharpness (1/rad), and the star decomposition: split a piece while its hull is more than
    max_hull_ratio times its volume, at most max_depth times, never below min_cells cells."""

    grid_2d: int = 256
    grid_3d: int = 72
    directions_2d: int = 180
    directions_3d: int = 400
    kappa: float = 4.0
    sharpness: float = 40.0
    max_hull_ratio: float = 1.6
    max_depth: int = 6
    min_cells: int = 8


@dataclass(frozen=True)
class SynthesisedModel:
    """One synthesised model: its params row (table offsets relative to its own `table`), dim, name, hull table."""

    row: np.ndarray
    dim: int
    name: str
    table: np.ndarray


def unit_directions(dim: int, count: int) -> np.ndarray:
    """Near-uniform unit vectors: `count` angles on the circle (2-D) or a Fibonacci sphere (3-D)."""
    if dim == 2:
        a = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
        return np.stack([np.cos(a), np.sin(a)], axis=1)
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    phi = np.pi * (1.0 + 5.0**0.5) * i
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _grid(lower: np.ndarray, upper: np.ndarray, cells: int) -> tuple[list[np.ndarray], np.ndarray]:
    """Cell-centre coordinates per axis and the cell width per axis (rad)."""
    width = (upper - lower) / cells
    return [lower[i] + (np.arange(cells) + 0.5) * width[i] for i in range(len(lower))], width


def occupancy(arm: PlanarArm, obstacle: Obstacle, link: int, lower: np.ndarray, upper: np.ndarray, cells: int,
              margin_m: float, certain: bool = False) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """Cells of link `link`'s (1-based) set on a grid over theta_1..theta_link: every cell that may hold a
    configuration within margin_m of the obstacle (step 1 above), or with certain=True only cells that lie wholly
    within it. Boxes are pre-screened by bounding circles so the exact test runs only on candidate cells."""
    axes, width = _grid(lower[:link], upper[:link], cells)
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, link)
    q = np.zeros((len(mesh), arm.dof))
    q[:, :link] = mesh
    lipschitz = float(sum(arm.links[:link])) * float(width.max()) / 2.0
    slack = margin_m - lipschitz if certain else margin_m + lipschitz
    occupied = np.zeros(len(mesh), dtype=bool)
    if isinstance(obstacle, Wall):
        occupied[:] = wall_clearance(arm, obstacle, q)[:, link - 1] < slack
    else:  # any bounded kind: its parts' bounding circles screen, its exact planar clearance decides
        centres, _, half = link_frames(arm, q)
        gap = np.min([np.linalg.norm(centres[:, link - 1] - np.array([c.cx, c.cy]), axis=1) - c.radius
                      for c in obstacle.broad_phase()], axis=0) - float(np.hypot(*half[link - 1]))
        candidates = np.nonzero(gap < slack)[0]
        occupied[candidates] = obstacle.clearance(arm, q[candidates])[:, link - 1] < slack
    return occupied.reshape((cells,) * link), axes, width


def star_hull(mask: np.ndarray, axes: list[np.ndarray], width: np.ndarray,
              opts: SynthesisOptions) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Steps 2-3 for one piece: reference point c, directions u_k, hull radii h_k (rad) and hull volume / piece
    volume (1 for a ball; large for a piece far from star-shaped about c)."""
    dim = mask.ndim
    box = ndimage.find_objects(mask.astype(np.int8))[0]  # work on the piece's bounding box, padded by a cell
    box = tuple(slice(max(s.start - 1, 0), s.stop + 1) for s in box)
    mask, axes = mask[box], [axes[i][box[i]] for i in range(dim)]
    depth = ndimage.distance_transform_edt(np.pad(mask, 1))[(slice(1, -1),) * dim]
    deepest = np.unravel_index(int(np.argmax(depth)), mask.shape)
    c = np.array([axes[i][deepest[i]] for i in range(dim)])
    boundary = mask & ~ndimage.binary_erosion(mask, border_value=0)
    idx = np.nonzero(boundary)
    x = np.stack([axes[i][idx[i]] for i in range(dim)], axis=1) - c
    r = np.linalg.norm(x, axis=1)
    delta = 0.5 * float(np.linalg.norm(width))
    dirs = unit_directions(dim, opts.directions_2d if dim == 2 else opts.directions_3d)
    alpha0 = np.pi / len(dirs) if dim == 2 else 1.2 * np.sqrt(4.0 * np.pi / len(dirs))
    reach_angle = np.where(r > delta, np.arcsin(np.minimum(1.0, delta / np.maximum(r, 1e-12))), np.pi) + alpha0
    cos_reach = np.cos(np.minimum(reach_angle, np.pi))
    hull = np.full(len(dirs), delta)
    for chunk in range(0, len(r), 4096):
        sl = slice(chunk, chunk + 4096)
        hit = dirs @ (x[sl] / np.maximum(r[sl], 1e-12)[:, None]).T >= cos_reach[sl][None, :]
        hull = np.maximum(hull, np.where(hit, (r[sl] + delta)[None, :], 0.0).max(axis=1))
    hull += opts.kappa * (1.0 - np.cos(alpha0))
    hull_volume = np.pi * np.mean(hull**2) if dim == 2 else 4.0 * np.pi / 3.0 * np.mean(hull**3)
    return c, dirs, hull, hull_volume / (mask.sum() * float(np.prod(width)))


def star_pieces(mask: np.ndarray, axes: list[np.ndarray], width: np.ndarray, opts: SynthesisOptions,
                depth: int = 0) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Split a component until each piece's star hull is at most opts.max_hull_ratio times its volume: halve it
    across its principal axis at the median, keep each half's connected parts, recurse (up to opts.max_depth)."""
    c, dirs, hull, ratio = star_hull(mask, axes, width, opts)
    if ratio <= opts.max_hull_ratio or depth >= opts.max_depth or mask.sum() < 2 * opts.min_cells:
        return [(c, dirs, hull)]
    box = ndimage.find_objects(mask.astype(np.int8))[0]
    sub, sub_axes = mask[box], [axes[i][box[i]] for i in range(mask.ndim)]
    idx = np.stack(np.nonzero(sub), axis=1).astype(float)
    centred = idx - idx.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    side = centred @ axis <= np.median(centred @ axis)
    pieces = []
    for half in (side, ~side):
        part = np.zeros_like(sub)
        part[tuple(idx[half].astype(int).T)] = True
        labels, count = ndimage.label(part, structure=np.ones((3,) * mask.ndim))
        for k in range(1, count + 1):
            pieces.extend(star_pieces(labels == k, sub_axes, width, opts, depth + 1))
    return pieces


def envelope(u: np.ndarray, dirs: np.ndarray, hull: np.ndarray, opts: SynthesisOptions) -> np.ndarray:
    """rho at many unit directions u (rows) at once: the log-sum-exp envelope of maps.STAR_TABLE, in numpy."""
    a = hull[None, :] - opts.kappa * (1.0 - u @ dirs.T)
    top = a.max(axis=1)
    return top + np.log(np.exp(opts.sharpness * (a - top[:, None])).sum(axis=1)) / opts.sharpness


def star_model(c: np.ndarray, dirs: np.ndarray, hull: np.ndarray, opts: SynthesisOptions, shell_rad: float,
               name: str) -> SynthesisedModel:
    """Step 4: the STAR_TABLE row and table of one piece, with R >= max rho (the log-sum-exp bound)."""
    dim = len(c)
    table = np.zeros((len(dirs), 4))
    table[:, :dim] = dirs
    table[:, 3] = hull
    row = np.zeros(maps.ROW)
    row[:dim] = c
    row[3], row[4], row[5], row[6] = 0, len(dirs), opts.kappa, opts.sharpness
    big_r = float(hull.max()) + np.log(len(dirs)) / opts.sharpness + 1e-3  # log-sum-exp <= max + log(n) / b
    row[7], row[8] = big_r, big_r + shell_rad
    return SynthesisedModel(row, dim, name, table)


def obstacle_models(arm: PlanarArm, obstacle: Obstacle, index: int, lower: np.ndarray, upper: np.ndarray,
                    margin_m: float, shell_rad: float, opts: SynthesisOptions = SynthesisOptions()
                    ) -> list[SynthesisedModel]:
    """Every synthesised model of one obstacle (obstacles[index]); raises SynthesisNotApplicable for link 1."""
    if arm.dof not in (2, 3):
        raise SynthesisNotApplicable(f"grid synthesis needs a 2- or 3-link arm, not {arm.dof}")
    kind = obstacle.TYPE
    link1, _, _ = occupancy(arm, obstacle, 1, lower, upper, opts.grid_2d, margin_m)
    if link1.any():
        raise SynthesisNotApplicable(f"obstacles[{index}]: link 1 can reach the {kind} (an interval of theta_1)")
    models: list[SynthesisedModel] = []
    column, axes2, width2 = occupancy(arm, obstacle, 2, lower, upper, opts.grid_2d, margin_m)
    sets = [(2, column, axes2, width2)]
    if arm.dof == 3:
        tip, axes3, width3 = occupancy(arm, obstacle, 3, lower, upper, opts.grid_3d, margin_m)
        covered, _, _ = occupancy(arm, obstacle, 2, lower, upper, opts.grid_3d, margin_m, certain=True)
        sets.append((3, tip & ~covered[:, :, None], axes3, width3))  # cells wholly in link 2's set: its model
    for link, occupied, axes, width in sets:
        labels, count = ndimage.label(occupied, structure=np.ones((3,) * occupied.ndim))
        for component in range(1, count + 1):
            pieces = star_pieces(labels == component, axes, width, opts)
            for p, (c, dirs, hull) in enumerate(pieces):
                name = f"{kind}[{index}] link {link} component {component} piece {p + 1}/{len(pieces)} (grid)"
                models.append(star_model(c, dirs, hull, opts, shell_rad, name))
    return models
