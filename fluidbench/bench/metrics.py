"""Path metrics, one implementation for every planner (docs/results.md): C-space and end-effector length, smoothness,
clearance, and the fixed-arc-length resampling they are measured on.

Every measured run column is one :class:`Metric` record in :data:`METRIC_REGISTRY` (name, unit, header, how it is
computed, which way is better, its tolerance and display scale, its OMPL benchmark property): the run schema
(fluidbench.bench.results.COLUMNS), the report's tables (fluidbench.analysis.report) and the OMPL log / Planner Arena
export (fluidbench.analysis.export) are derived from it, and :func:`path_metrics` computes every metric that has a
``compute``. Adding a metric is one entry here plus its row in docs/results.md (docs/results.md, "Adding a metric").

Paths are (n, dof) arrays of absolute link angles, rad. Continuous joints: pass ``wrap`` (per-joint flags, as
``problem.bounds.wrap``; :func:`path_metrics` does) and each step of a wrapped joint is taken as the shortest
angular difference, in [-pi, pi) (the motion OMPL's SO2 space interpolates). Without ``wrap`` joints are plain reals;
paths from :mod:`fluidbench.planning.ompl.space` are already unwrapped, so both readings agree on them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fluidbench.world.arm import PlanarArm
from fluidbench.world.geometry import clearance

if TYPE_CHECKING:
    from fluidbench.world.problem import Problem
    from fluidbench.world.scene import Scene

__all__ = ["DEFAULT_STEP_RAD", "METRIC_REGISTRY", "Metric", "PathSample", "clearance_min", "ee_path_length",
           "metric", "path_length", "path_metrics", "resample", "smoothness", "steps"]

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


@dataclass(frozen=True)
class PathSample:
    """One returned path as the path metrics see it: ``path`` the waypoints (n, dof), rad; ``fine`` the path
    resampled every ``step`` rad (:func:`resample`); ``wrap`` the wrapped joints (None: none)."""

    problem: Problem
    path: np.ndarray
    fine: np.ndarray
    wrap: Sequence[bool] | None


@dataclass(frozen=True)
class Metric:
    """One measured column of the run table, and everything every table, report and export needs to know of it.

    name: the run column (a ``derived`` one is computed by the report from ``censored_from``, not stored).
    unit: "s", "rad", "m", "1/rad^2" or "" (a count, a flag). header: the report's column header, unit as shown.
    description: what it is (docs/results.md says the same). compute: PathSample -> value for a path metric the
    harness computes on every solved, finite path (:func:`path_metrics`); None: recorded by the harness (timings,
    counters, the simplification stage). higher_is_better: the report marks the largest median best (else the
    smallest). tolerance: medians this close (absolute) to the best tie with it. scale: shown value = value * scale
    (1e3: s shown as ms). ompl_property: (name, SQL type) in the OMPL benchmark log and the Planner Arena database,
    or None. dtype: "float", "int" or "bool" (the run table's dtype). summary: the runs the report summarises it over:
    "valid" (times: stats.VALID_TIME_RULE), "solved" (path metrics), "all" (work spent, censored times) or None (not
    summarised). marked: best-marked in the report. per_checker: compared only between presets with the same
    checker. censored_from: a derived time: that column over every run, a failed one counted as its budget.
    plot_label: the axis label (unit included) of its panel in the metrics figure (fluidbench.analysis.plots), drawn
    over the runs ``summary`` names; None: no panel.
    """

    name: str
    unit: str
    header: str
    description: str
    compute: Callable[[PathSample], float | int] | None = None
    higher_is_better: bool = False
    tolerance: float = 0.0
    scale: float = 1.0
    ompl_property: tuple[str, str] | None = None
    dtype: str = "float"
    summary: str | None = None
    marked: bool = True
    per_checker: bool = False
    censored_from: str | None = None
    plot_label: str | None = None

    @property
    def derived(self) -> bool:
        """True for a metric the report derives (not a run column)."""
        return self.censored_from is not None


METRIC_REGISTRY: tuple[Metric, ...] = (
    # the report's metric columns, in table order
    Metric("time_s", "s", "time (ms)", "wall time of solve (perf_counter), s", scale=1e3,
           ompl_property=("time", "REAL"), summary="valid", plot_label="solve time (s, valid runs)"),
    Metric("time_censored_s", "s", "time to valid (ms, fail = budget)",
           "time_s over every run, a failed or invalid run counted as its budget_s, s", scale=1e3, summary="all",
           censored_from="time_s"),
    Metric("first_solution_s", "s", "first solution (ms)", "planner-reported time of its first solution, s",
           scale=1e3, ompl_property=("first solution time", "REAL"), summary="valid"),
    Metric("setup_s", "s", "setup (ms)", "per-problem setup of the planner, s", scale=1e3,
           ompl_property=("setup time", "REAL"), summary="valid"),
    Metric("path_length", "rad", "path length (rad)", "C-space length of the returned path, rad",
           lambda p: path_length(p.path, p.wrap), ompl_property=("solution length", "REAL"), summary="solved",
           plot_label="path length (rad)"),
    Metric("path_length_simplified", "rad", "simplified length (rad)",
           "C-space length after the shared OMPL PathSimplifier stage, rad",
           ompl_property=("simplified solution length", "REAL"), summary="solved",
           plot_label="simplified path length (rad)"),
    Metric("ee_path_length", "m", "EE path length (m)",
           "end-effector path length on the path resampled every 0.05 rad, m",
           lambda p: float(np.sum(np.linalg.norm(np.diff(p.problem.arm.end_effector(p.fine), axis=0), axis=1))),
           ompl_property=("end effector path length", "REAL"), summary="solved"),
    Metric("smoothness", "1/rad^2", "smoothness",
           "OMPL's PathGeometric::smoothness formula on the resampled path (lower is smoother)",
           lambda p: smoothness(p.fine), tolerance=SMOOTHNESS_FLOOR,
           ompl_property=("solution smoothness resampled", "REAL"), summary="solved",
           plot_label="smoothness (1/rad², lower = smoother)"),
    Metric("clearance_min", "m", "min clearance (m)",
           "minimum FCL distance between arm and obstacles along the resampled path, m",
           lambda p: states_clearance_min(p.problem.scene, p.fine), higher_is_better=True,
           ompl_property=("solution clearance", "REAL"), summary="solved", plot_label="min clearance (m)"),
    Metric("checks", "", "checks",
           "validity-checker calls made by the planner during solve (compare only within one checker kind)",
           ompl_property=("checks", "INTEGER"), dtype="int", summary="all", per_checker=True),
    Metric("field_evals", "", "field evals",
           "fluid planner: velocity-field evaluations during solve (NaN for OMPL planners)", summary="all",
           marked=False),
    Metric("models", "", "models", "fluid planner: obstacle models in the field (NaN for OMPL planners)",
           summary="all", marked=False),
    # recorded, exported, not summarised
    Metric("cpu_s", "s", "CPU time (ms)", "process time of solve, s", scale=1e3, ompl_property=("cpu time", "REAL")),
    Metric("recheck_s", "s", "re-check (ms)", "the harness's strict FCL re-check of the path, s", scale=1e3,
           ompl_property=("recheck time", "REAL")),
    Metric("simplify_s", "s", "simplification (ms)", "the shared OMPL PathSimplifier stage, s", scale=1e3,
           ompl_property=("simplification time", "REAL")),
    Metric("smoothness_raw", "1/rad^2", "smoothness (waypoints)",
           "the same formula on the returned waypoints, as OMPL reports it", lambda p: smoothness(p.path, p.wrap),
           ompl_property=("solution smoothness", "REAL")),
    Metric("smoothness_simplified", "1/rad^2", "simplified smoothness",
           "smoothness of the simplified path's waypoints", ompl_property=("simplified solution smoothness", "REAL")),
    Metric("valid_simplified", "", "simplified valid", "the simplified path passes the strict re-check",
           ompl_property=("simplified valid", "BOOLEAN"), dtype="bool"),
    Metric("waypoints", "", "waypoints", "number of waypoints of the returned path", lambda p: int(len(p.path)),
           dtype="int"),
)
"""Every measured run column (:class:`Metric`); the report's metric columns first, in table order."""


def metric(name: str) -> Metric:
    """The registry entry of a metric (KeyError naming the known ones)."""
    for m in METRIC_REGISTRY:
        if m.name == name:
            return m
    raise KeyError(f"unknown metric {name!r} (known: {', '.join(m.name for m in METRIC_REGISTRY)})")


def path_metrics(problem: Problem, path: np.ndarray, step: float = DEFAULT_STEP_RAD,
                 registry: Sequence[Metric] = METRIC_REGISTRY) -> dict[str, float | int]:
    """The path metrics of one path of a problem: every registry metric with a ``compute``, on one
    :class:`PathSample` (wrapped joints as ``problem.bounds.wrap``, resampled once every ``step`` rad).

    path_length (rad, on the waypoints), ee_path_length (m, resampled), smoothness (resampled),
    smoothness_raw (waypoints, as OMPL reports it), clearance_min (m, resampled), waypoints (count).
    """
    p = _as_path(path)
    wrap = problem.bounds.wrap if any(problem.bounds.wrap) else None
    sample = PathSample(problem, p, resample(p, step, wrap), wrap)
    return {m.name: m.compute(sample) for m in registry if m.compute is not None}
