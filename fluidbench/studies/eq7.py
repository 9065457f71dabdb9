"""The paper's Fig. 7, reproduced outside the FCL benchmark (``fluidbench paper`` writes its figure and
results/reference/eq7.json): fluid flow about a sphere in S-space mapped through eq. 7, q = cbrt(s).

Fig. 7: the rounded cube of eq. 7, q_i = cbrt(s_i): the S-space sphere |s| < R is sent onto the C-space set
sum_i q_i^6 < R^2. **Planned outside the FCL benchmark** (:func:`cube_root_demo`): validity in the suite is
always FCL's, and no workspace obstacle has this C-obstacle. A C-obstacle's part that a bounded C-space set can
hold comes from link 3 only (link 1 and 2 sets are extruded over all theta_3, the cube is bounded in theta_3), and
measured on a lattice (:func:`cube_workspace_bounds`, width-less arm): the largest workspace obstacle whose
C-obstacle stays inside the cube fills only ~72 % of it, and the smallest one whose C-obstacle covers the cube
gives one ~5.6 times its volume. So Fig. 7 is the paper's own demonstration — fluid flow
about the sphere in S-space mapped through q = cbrt(s) — and the sampling planners are not run on it (the table
says so). The paper's Fig. 5(b) "resulting boundary" can only be an approximate sketch.

The cube-root map is not a diffeomorphism: dq_i/ds_i = 1 / (3 s_i^(2/3)) = 1 / (3 q_i^2) is unbounded on every
coordinate plane q_i = 0, which any path from one side of the cube to the other crosses. Measured: ||dq/ds|| on
the path's samples (it grows as the sample spacing shrinks), the path crosses each plane at right angles (its
tangent is e_i there), and integrating the paper's eq. 11 (q_dot = f'(s) s_dot) in C-space at unit C-space
speed reproduces the mapped S-space streamline; with the paper's time parametrisation the C-space speed would
blow up at each crossing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CUBE_GOAL", "CUBE_START", "CubeDemo", "cube_root_demo", "cube_workspace_bounds", "plot_cube_demo"]

FORMATS = ("png", "pdf")
"""The figure's file formats (``fluidbench paper`` writes every figure in them)."""

CUBE_START = (-1.4, -1.2, -1.1)
CUBE_GOAL = (1.3, 1.35, 1.1)
"""Fig. 7's C-space start and goal (the paper gives them only in the figure): on either side of the rounded cube,
not on its symmetry axes (a start, goal and centre on one line stall at the front stagnation point)."""


@dataclass(frozen=True)
class CubeDemo:
    """The Fig. 7 demonstration: the S-space streamline about the sphere (s_path), its image q = cbrt(s) (q_path),
    the C-space integration of eq. 11 at unit speed (q_eq11), ||dq/ds|| at every q_path sample, and the numbers."""

    start: np.ndarray
    goal: np.ndarray
    radius: float
    s_path: np.ndarray
    q_path: np.ndarray
    q_eq11: np.ndarray
    jacobian_norm: np.ndarray
    stats: dict[str, Any] = field(default_factory=dict)


def _cube_flow(radius: float, source: np.ndarray, sink: np.ndarray):
    from fluidbench.planning.fluid.flow import flow_velocity

    centre = np.zeros(3)
    return lambda s: flow_velocity(s, centre, radius, source, sink)


def _dq_ds(s: np.ndarray) -> np.ndarray:
    """Diagonal of dq/ds for q = cbrt(s): 1 / (3 cbrt(s)^2) (inf on a coordinate plane)."""
    with np.errstate(divide="ignore"):
        return 1.0 / (3.0 * np.cbrt(s) ** 2)


def _s_step(s: np.ndarray, u: np.ndarray, step_rad: float, max_step: float = 0.05) -> float:
    """The S-space step along u after which no C-space coordinate q_i = cbrt(s_i) has moved by more than step_rad:
    exactly, since cbrt is monotone: coordinate i reaches cbrt(s_i) + sign(u_i) step_rad at
    |(cbrt(s_i) + sign(u_i) step_rad)^3 - s_i| / |u_i| (near s_i = 0 the S-step shrinks, dq/ds being unbounded)."""
    q = np.cbrt(s)
    hs = max_step
    for i in range(len(s)):
        if u[i] != 0.0:
            hs = min(hs, abs((q[i] + math.copysign(step_rad, u[i])) ** 3 - s[i]) / abs(u[i]))
    return hs


def cube_root_demo(start: Sequence[float] = CUBE_START, goal: Sequence[float] = CUBE_GOAL, radius: float = 1.0,
                   step_rad: float = 0.01, source_offset: float = 0.1, tol_rad: float = 0.02,
                   max_steps: int = 20000) -> CubeDemo:
    """Plan Fig. 7: sink at s_d = goal^3, source source_offset behind s_0 = start^3 (eq. 1), the sphere |s| < radius
    by the sphere theorem (Weiss images, fluidbench.planning.fluid.flow), mapped by q = cbrt(s) (eq. 7).

    (A) the S-space streamline, integrated by midpoint steps along the unit S-space direction with the S-step
    shortened so that no C-space coordinate moves by more than step_rad in a step (:func:`_s_step`; near a plane
    s_i = 0 the S-step -> 0), mapped to C-space; (B) the paper's eq. 11 integrated in C-space: q_dot = f'(s) s_dot with s = q^3, midpoint steps of
    step_rad along q_dot / |q_dot|. Both stop within tol_rad of the goal and end with a straight hop to it.
    """
    q0, qg = np.asarray(start, float), np.asarray(goal, float)
    s0, sg = q0**3, qg**3
    direction = (sg - s0) / np.linalg.norm(sg - s0)
    velocity = _cube_flow(radius, s0 - source_offset * direction, sg)

    def unit(v: np.ndarray) -> np.ndarray:
        n = np.linalg.norm(v)
        return v / n if n > 0 and np.isfinite(n) else np.zeros_like(v)

    s, pts = s0.copy(), [s0.copy()]
    reached_a = False
    for _ in range(max_steps):
        if np.linalg.norm(np.cbrt(s) - qg) <= tol_rad:
            reached_a = True
            break
        u = unit(velocity(s))
        hs = _s_step(s, u, step_rad)
        s = s + hs * unit(velocity(s + 0.5 * hs * u))
        pts.append(s.copy())
    s_path = np.vstack(pts + [sg[None, :]])
    q_path = np.cbrt(s_path)

    def q_dot(q: np.ndarray) -> np.ndarray:
        s_ = q**3
        return unit(_dq_ds(s_) * velocity(s_))

    q, pts_b, reached_b = q0.copy(), [q0.copy()], False
    for _ in range(max_steps):
        if np.linalg.norm(q - qg) <= tol_rad:
            reached_b = True
            break
        q = q + step_rad * q_dot(q + 0.5 * step_rad * q_dot(q))
        pts_b.append(q.copy())
    q_eq11 = np.vstack(pts_b + [qg[None, :]])
    jac = np.max(_dq_ds(s_path), axis=1)
    return CubeDemo(q0, qg, float(radius), s_path, q_path, q_eq11, jac,
                    _cube_stats(q0, qg, radius, s_path, q_path, q_eq11, jac, reached_a, reached_b, step_rad))


def _cube_stats(q0, qg, radius, s_path, q_path, q_eq11, jac, reached_a, reached_b, step_rad) -> dict[str, Any]:
    from scipy.spatial import cKDTree

    from fluidbench.bench.metrics import path_length, resample, smoothness

    def cube_level(q: np.ndarray) -> np.ndarray:  # (sum q^6)^(1/6) / R^(1/3): 1 on the rounded cube's surface
        return (np.sum(q**6, axis=1)) ** (1 / 6) / radius ** (1 / 3)

    crossings = []
    for i in range(3):
        for k in np.flatnonzero(np.sign(q_path[:-1, i]) * np.sign(q_path[1:, i]) < 0):
            d = q_path[k + 1] - q_path[k]
            angle = math.degrees(math.acos(min(1.0, abs(d[i]) / max(np.linalg.norm(d), 1e-300))))
            crossings.append({"axis": i + 1, "sample": int(k), "dq_ds_norm": float(max(jac[k], jac[k + 1])),
                              "angle_to_axis_deg": angle,
                              "nearest_q_rad": float(min(abs(q_path[k, i]), abs(q_path[k + 1, i])))})
    near = np.array([c["nearest_q_rad"] for c in crossings]) if crossings else np.zeros(0)
    hausdorff = max(cKDTree(q_path).query(q_eq11)[0].max(), cKDTree(q_eq11).query(q_path)[0].max())
    straight = float(np.linalg.norm(qg - q0))
    return {
        "start_rad": q0.tolist(), "goal_rad": qg.tolist(), "sphere_radius": radius,
        "cube_half_width_rad": radius ** (1 / 3),
        "reached_s_streamline": bool(reached_a), "reached_eq11": bool(reached_b),
        "samples_s_streamline": len(s_path), "samples_eq11": len(q_eq11),
        "path_length_s": path_length(s_path), "path_length_rad": path_length(q_path),
        "path_length_eq11_rad": path_length(q_eq11), "straight_line_rad": straight,
        "smoothness": smoothness(resample(q_path, 0.05)), "smoothness_eq11": smoothness(resample(q_eq11, 0.05)),
        "min_sphere_level": float(np.min(np.linalg.norm(s_path, axis=1)) / radius),
        "min_cube_level": float(cube_level(q_path).min()), "min_cube_level_eq11": float(cube_level(q_eq11).min()),
        "hausdorff_eq11_vs_mapped_rad": float(hausdorff),
        "plane_crossings": crossings,
        "max_dq_ds_norm": float(np.max(jac[np.isfinite(jac)])),
        "max_dq_ds_at_rad": float(near.min()) if len(near) else math.nan,
        "c_step_rad": step_rad,
        "max_crossing_angle_deg": float(max((c["angle_to_axis_deg"] for c in crossings), default=math.nan)),
    }


def _worst_cube_level(cells: np.ndarray, p: np.ndarray, base: np.ndarray) -> np.ndarray:
    """For each workspace point x: max over lattice (q1, q2) with |x - p| <= 1 of q1^6 + q2^6 + atan2(x - p)^6 (-inf if
    link 3 cannot reach x from any lattice point). Compiled on first use."""
    import numba

    global _WORST
    if _WORST is None:
        @numba.njit(cache=True)
        def kernel(cells, p, base):  # pragma: no cover - compiled
            out = np.full(cells.shape[0], -np.inf)
            for i in range(cells.shape[0]):
                best = -np.inf
                for j in range(p.shape[0]):
                    dx = cells[i, 0] - p[j, 0]
                    dy = cells[i, 1] - p[j, 1]
                    if dx * dx + dy * dy <= 1.0:
                        v = base[j] + math.atan2(dy, dx) ** 6
                        best = max(best, v)
                out[i] = best
            return out
        _WORST = kernel
    return _WORST(cells, p, base)


_WORST = None


def cube_workspace_bounds(radius: float = 1.0, cell_m: float = 0.04, grid: int = 361, c_grid: int = 61,
                          link_samples: int = 41) -> dict[str, Any]:
    """How well can a workspace obstacle give the rounded cube sum q_i^6 < R^2 as its C-obstacle? (3R, links 1 m,
    width-less links, absolute angles; a bounded C-space set can only come from link 3, since the sets of links 1
    and 2 extend over every theta_3.) On square workspace cells of side cell_m:

    - outer: the cells link 3 touches from some configuration inside the cube (c_grid^3 lattice, link sampled at
      link_samples points): the least obstacle whose C-obstacle contains the cube.
    - inner: the outer cells whose centre x link 3 can reach only from inside the cube. Link 3 passes through x
      exactly at (q1, q2, atan2(x - p(q1, q2))) with |x - p| <= 1, p = the joint-2 position; x is kept when the
      largest sum q^6 over a grid x grid lattice of (q1, q2) stays below R^2, and |x| > 2 m (link 2 reaches
      nearer points, and its set spans every theta_3). A lattice can miss a configuration, so this obstacle is if
      anything too large: its C-obstacle's share of the cube is an upper bound.
    The C-obstacles of both (lattice configurations whose link 2 or 3 meets a kept cell) are compared with the
    cube's volume (its lattice points). Returns the counts and shares. Measured 2026-12-13: inner 0.72 of the
    cube, outer 5.5-5.6 times its volume, stable from (cell 0.04 m, 361^2, 61^3) to (0.02 m, 1441^2, 81^3).
    """
    r2 = radius**2
    n_cells = int(round(6.0 / cell_m))
    b = np.linspace(-np.pi, np.pi, c_grid)
    q = np.stack(np.meshgrid(b, b, b, indexing="ij"), axis=-1).reshape(-1, 3)
    cube = np.sum(q**6, axis=1) < r2
    t = np.linspace(0.0, 1.0, link_samples)
    j1 = np.stack([np.cos(q[:, 0]), np.sin(q[:, 0])], axis=-1)
    j2 = j1 + np.stack([np.cos(q[:, 1]), np.sin(q[:, 1])], axis=-1)
    u3 = np.stack([np.cos(q[:, 2]), np.sin(q[:, 2])], axis=-1)

    def index(points: np.ndarray) -> np.ndarray:
        k = np.clip(np.floor((points + 3.0) / cell_m).astype(np.int64), 0, n_cells - 1)
        return k[..., 0] * n_cells + k[..., 1]

    link3 = index(j2[:, None, :] + t[None, :, None] * u3[:, None, :])
    link2 = index(j1[:, None, :] + t[None, :, None] * (j2 - j1)[:, None, :])
    outer = np.zeros(n_cells * n_cells, dtype=bool)
    outer[np.unique(link3[cube])] = True
    ids = np.flatnonzero(outer)
    centres = np.stack([(ids // n_cells + 0.5) * cell_m - 3.0, (ids % n_cells + 0.5) * cell_m - 3.0], axis=1)
    a = np.linspace(-np.pi, np.pi, grid)
    a1, a2 = (m.ravel() for m in np.meshgrid(a, a, indexing="ij"))
    p = np.ascontiguousarray(np.stack([np.cos(a1) + np.cos(a2), np.sin(a1) + np.sin(a2)], axis=-1))
    worst = _worst_cube_level(np.ascontiguousarray(centres), p, np.ascontiguousarray(a1**6 + a2**6))
    keep = (np.linalg.norm(centres, axis=1) > 2.0) & np.isfinite(worst) & (worst < r2)
    inner = np.zeros_like(outer)
    inner[ids[keep]] = True

    def c_obstacle(kept: np.ndarray) -> np.ndarray:
        return kept[link3].any(axis=1) | kept[link2].any(axis=1)

    c_in, c_out = c_obstacle(inner), c_obstacle(outer)
    volume = float(cube.sum())
    return {
        "cell_m": cell_m, "q_lattice": grid, "c_lattice": c_grid,
        "inner_obstacle_cells": int(inner.sum()), "outer_obstacle_cells": int(outer.sum()),
        "inner_cobstacle_share_of_cube": float((c_in & cube).sum() / volume),
        "inner_cobstacle_outside_cube_share": float((c_in & ~cube).sum() / volume),
        "outer_cobstacle_volume_over_cube": float(c_out.sum() / volume),
        "outer_covers_cube_share": float((c_out & cube).sum() / volume),
    }


def plot_cube_demo(demo: CubeDemo, out: str | Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Fig. 7 reproduced: (a) S-space sphere and streamline, (b) the rounded cube q = cbrt(s) of the sphere with the
    mapped path and the eq. 11 C-space integration, (c) ||dq/ds|| along the path (log), the plane crossings marked."""
    from fluidbench.analysis.plots import save_figure
    from fluidbench.analysis.style import MAX_ASPECT, new_figure, suptitle

    polar, azim = np.meshgrid(np.linspace(0, np.pi, 25), np.linspace(0, 2 * np.pi, 49), indexing="ij")
    sphere = demo.radius * np.stack([np.sin(polar) * np.cos(azim), np.sin(polar) * np.sin(azim), np.cos(polar)], -1)
    cube = np.cbrt(sphere)
    fig = new_figure(5.2 * MAX_ASPECT, 5.2)  # on its own Agg canvas: the caller's backend is left alone
    for k, (pts, surface, title, label) in enumerate((
            (demo.s_path, sphere, "(a) S-space: flow about the sphere |s| < R", "s"),
            (demo.q_path, cube, "(b) C-space: q = cbrt(s), the rounded cube sum q_i^6 < R^2", "q"))):
        ax = fig.add_subplot(1, 3, k + 1, projection="3d", computed_zorder=False)
        ax.plot_wireframe(surface[..., 0], surface[..., 1], surface[..., 2], color="0.55", lw=0.4, rstride=2,
                          cstride=2)
        ax.plot(*pts.T, color="tab:blue", lw=2, label="streamline (S-space, mapped)" if k else "streamline")
        if k:
            ax.plot(*demo.q_eq11.T, "--", color="tab:orange", lw=1.3, label="eq. 11 integrated in C-space")
        ax.scatter(*pts[0], color="tab:green", s=40, depthshade=False, label="start")
        ax.scatter(*pts[-1], color="tab:red", marker="*", s=90, depthshade=False, label="goal")
        unit = "" if label == "s" else " (rad)"
        ax.set_xlabel(f"{label}1{unit}")
        ax.set_ylabel(f"{label}2{unit}")
        ax.set_zlabel(f"{label}3{unit}")
        ax.set_title(title, fontsize=9)
        if k:
            ax.set_box_aspect((1, 1, 1))
            lim = float(np.abs(pts).max()) * 1.05
            ax.set_xlim(-lim, lim), ax.set_ylim(-lim, lim), ax.set_zlim(-lim, lim)
        else:
            ax.set_box_aspect(tuple(np.ptp(pts, axis=0) / np.ptp(pts, axis=0).max()))
        ax.legend(fontsize=7, loc="upper left")
    ax = fig.add_subplot(1, 3, 3)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(demo.q_path, axis=0), axis=1))])
    ax.semilogy(arc, demo.jacobian_norm, color="tab:blue", lw=1.2)
    for c in demo.stats.get("plane_crossings", []):
        ax.axvline(arc[c["sample"]], color="tab:red", lw=0.8, ls=":")
        ax.text(arc[c["sample"]], demo.jacobian_norm[np.isfinite(demo.jacobian_norm)].min(), f" q{c['axis']} = 0 ",
                color="tab:red", fontsize=7, va="bottom", ha="right", rotation=90)
    ax.set_xlabel("C-space arc length along the path (rad)")
    ax.set_ylabel("||dq/ds|| = max_i 1 / (3 q_i^2)")
    ax.set_title(f"(c) the map's Jacobian blows up on every plane q_i = 0 (samples every {demo.stats['c_step_rad']} "
                 "rad)", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    suptitle(fig, "Fig. 7 reproduced (C-space only, outside the FCL benchmark): eq. 7 maps the S-space sphere onto "
                  "a rounded cube")
    return save_figure(fig, out, formats)
