"""Path metrics, one implementation for every planner (docs/results.md): C-space and end-effector length, smoothness,
clearance, and the fixed-arc-length resampling they are measured on.

Paths are (n, dof) arrays of absolute link angles, rad. Continuous joints: pass ``wrap`` (per-joint flags, as
``problem.bounds.wrap``; :func:`path_metrics` does) and each step of a wrapped joint is taken as the shortest
angular difference, in [-pi, pi) (the motion OMPL's SO2 space interpolates). Without ``wrap`` joints are plain reals;
paths from :mod:`fluidbench.planning.ompl.space` are already unwrapped, so both readings agree on them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from fluidbench.world.arm import PlanarArm
from fluidbench.world.geometry import clearance

if TYPE_CHECKING:
    from fluidbench.world.problem import Problem
    from fluidbench.world.scene import Scene

__all__ = ["DEFAULT_STEP_RAD", "steps", "resample", "path_length", "ee_path_length", "smoothness", "clearance_min",
           "path_metrics"]

DEFAULT_STEP_RAD = 0.05
SMOOTHNESS_FLOOR = 1.0
"""Smoothness differences at or below this mean nothing: on a path resampled every DEFAULT_STEP_RAD a single kink
of 0.05 rad (2.9 degrees) scores (2 * 0.05 / (2 * 0.05))^2 = 1, so two paths below it are both straight to the eye."""
"""Arc-length step of the resampled path, rad (C-space, Euclidean)."""


def _as_path(path: np.ndarray) -> np.ndarray:
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or len(p) == 0:
        raise ValueError(f"a path must have shape (n >= 1, dof), got {p.shape}")
    return p


def steps(path: np.ndarray, wrap: Sequence[bool] | None = None) -> np.ndarray:
    """Waypoint differences path[i+1] - path[i], shape (n-1, dof), rad; shortest angular ones on wrapped joints."""
    d = np.diff(_as_path(path), axis=0)
    if wrap is not None and any(wrap):
        cols = np.flatnonzero(np.asarray(wrap, dtype=bool))
        d[:, cols] = (d[:, cols] + np.pi) % (2.0 * np.pi) - np.pi
    return d


def _unwrapped(path: np.ndarray, wrap: Sequence[bool] | None) -> np.ndarray:
    """The path with wrapped joints made continuous from path[0] (each step the shortest difference)."""
    p = _as_path(path)
    if wrap is None or not any(wrap):
        return p
    return np.vstack([p[:1], p[:1] + np.cumsum(steps(p, wrap), axis=0)])


def path_length(path: np.ndarray, wrap: Sequence[bool] | None = None) -> float:
    """C-space length sum_i |q_{i+1} - q_i|_2, rad: exact for the straight segments between waypoints."""
    return float(np.sum(np.linalg.norm(steps(path, wrap), axis=1)))


def resample(path: np.ndarray, step: float = DEFAULT_STEP_RAD, wrap: Sequence[bool] | None = None) -> np.ndarray:
    """The path sampled at equal C-space arc length: m + 1 points at arc length s_k = k L / m, m = ceil(L / step),
    so consecutive samples are L / m <= step apart along the path (rad) and the first and last points are the
    original endpoints (exactly; on wrapped joints the last is the unwrapped equivalent of the original).

    Samples lie on the original polyline; inner waypoints are not kept, so a corner between two samples is cut
    by their chord and the resampled length is <= the original (it tends to it as step -> 0). Zero-length
    segments are skipped. A path of zero length gives its two endpoints (one point for a one-point path).
    """
    if not (step > 0 and math.isfinite(step)):
        raise ValueError(f"step must be finite and positive, got {step!r}")
    p = _unwrapped(path, wrap)
    if len(p) == 1:
        return p.copy()
    d = np.diff(p, axis=0)
    seg = np.linalg.norm(d, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    if total == 0.0:
        return p[[0, -1]].copy()
    m = max(1, math.ceil(total / step - 1e-9))  # tolerance: an exact multiple of step must not add a sample
    s = np.linspace(0.0, total, m + 1)
    # segment of each sample: the last one starting at or before it (skips zero-length segments), clipped
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(seg[idx] > 0.0, (s - cum[idx]) / seg[idx], 0.0)
    out = p[idx] + np.clip(t, 0.0, 1.0)[:, None] * d[idx]
    out[0] = p[0]
    out[-1] = p[-1]
    return out


def ee_path_length(
    arm: PlanarArm, path: np.ndarray, step: float = DEFAULT_STEP_RAD, wrap: Sequence[bool] | None = None
) -> float:
    """End-effector path length, m: the sum of tip chords over the path resampled at ``step`` (rad).

    (Chords between sparse waypoints would flatter sparse paths; the resampled chord sum is within O(step^2)
    per unit length of the true tip arc length.)
    """
    tip = arm.end_effector(resample(path, step, wrap))
    return float(np.sum(np.linalg.norm(np.diff(tip, axis=0), axis=1)))


def smoothness(path: np.ndarray, wrap: Sequence[bool] | None = None) -> float:
    """OMPL's PathGeometric::smoothness on the given waypoints (1/rad^2; 0 = straight; lower is smoother).

    For consecutive waypoints s0, s1, s2 with a = d(s0, s1), b = d(s1, s2), c = d(s0, s2) (Euclidean, rad):
    cos = (a^2 + b^2 - c^2) / (2 a b) (law of cosines); if -1 < cos < 1, the turning angle is
    theta = pi - acos(cos) and the term k^2 with k = 2 theta / (a + b) is added. Collinear triples (cos = -1),
    exact reversals (cos = 1) and zero-length segments (NaN) add nothing, as in OMPL
    (ompl/src/ompl/geometric/src/PathGeometric.cpp). The value grows with waypoint density: compare planners on
    resampled paths (:func:`path_metrics`).
    """
    p = _unwrapped(path, wrap)
    if len(p) < 3:
        return 0.0
    d = np.diff(p, axis=0)
    seg = np.sqrt(np.sum(d * d, axis=1))
    a, b = seg[:-1], seg[1:]
    chord = p[2:] - p[:-2]
    c = np.sqrt(np.sum(chord * chord, axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = (a * a + b * b - c * c) / (2.0 * a * b)
        ok = (cos > -1.0) & (cos < 1.0)
        k = 2.0 * (np.pi - np.arccos(np.where(ok, cos, 0.0))) / (a + b)
    return float(np.sum(np.where(ok, k * k, 0.0)))


SCREEN_BAND_M = 2e-6  # planar-vs-FCL agreement is 1e-6 m: every state that can be FCL's minimum is within this band


def clearance_min(
    scene: Scene, path: np.ndarray, step: float = DEFAULT_STEP_RAD, wrap: Sequence[bool] | None = None
) -> float:
    """Minimum FCL distance (``scene.distance``, m; <= 0 in collision) over the path resampled at ``step`` (rad).

    The exact planar clearance (:func:`fluidbench.world.geometry.clearance`, equal to FCL's outside a 1e-6 m band) finds
    the states within SCREEN_BAND_M of the minimum; FCL's distance at those states is the value (FCL stays the
    judge, at a fraction of the cost of calling it on every state). +inf without obstacles. Not a validity check
    (clearance between samples can be lower); does not count checks.
    """
    return states_clearance_min(scene, resample(path, step, wrap))


def states_clearance_min(scene: Scene, states: np.ndarray) -> float:
    """Minimum FCL distance over the given states (m), screened by the exact planar clearance (see clearance_min)."""
    if not scene.obstacles:
        return float("inf")
    planar = clearance(scene.arm, scene.obstacles, states)
    near = states[planar <= planar.min() + SCREEN_BAND_M]
    return float(min(scene.distance(q) for q in near))


def path_metrics(problem: Problem, path: np.ndarray, step: float = DEFAULT_STEP_RAD) -> dict[str, float | int]:
    """The docs/results.md path metrics of one path of a problem (wrapped joints as ``problem.bounds.wrap``).

    path_length (rad, on the waypoints), ee_path_length (m, resampled), smoothness (resampled),
    smoothness_raw (waypoints, as OMPL reports it), clearance_min (m, resampled), waypoints (count).
    """
    p = _as_path(path)
    wrap = problem.bounds.wrap if any(problem.bounds.wrap) else None
    fine = resample(p, step, wrap)
    tip = problem.arm.end_effector(fine)
    return {
        "path_length": path_length(p, wrap),
        "ee_path_length": float(np.sum(np.linalg.norm(np.diff(tip, axis=0), axis=1))),
        "smoothness": smoothness(fine),
        "smoothness_raw": smoothness(p, wrap),
        "clearance_min": states_clearance_min(problem.scene, fine),
        "waypoints": int(len(p)),
    }
