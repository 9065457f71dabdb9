"""The simulator's collision judge (the package doc, fluidbench.bench.dynamic, "Collision"): a Scene of its own,
re-posed at any time of the episode, every tick interval swept at 1 mm; and the re-check of a recorded trajectory."""

from __future__ import annotations

import math

import numpy as np

from fluidbench.bench.dynamic.episode import SAMPLE_M
from fluidbench.world.geometry import clearance
from fluidbench.world.problem import Problem
from fluidbench.world.scene import Scene

SCREEN_BAND_M = 1e-4
"""An interval whose exact planar clearance bound stays above this (m) is not handed to FCL (the band of the
harness's strict re-check: 100x the band in which geometry and FCL are tested to agree)."""

def _arm_sweep_m(problem: Problem, q0: np.ndarray, q1: np.ndarray) -> float:
    """Bound on how far any arm point moves along the linear joint motion q0 -> q1, m (the package doc, "Collision")."""
    arm = problem.arm
    radii = np.hypot(np.asarray(arm.links), 0.5 * arm.width)
    return float(np.sum(radii * np.abs(q1 - q0)))


class Judge:
    """The simulator's collision judge: its own FCL Scene, posed at any time of the episode."""

    def __init__(self, problem: Problem, scale: float, sample_m: float = SAMPLE_M) -> None:
        self.problem, self.scale, self.sample_m = problem, scale, sample_m
        self.scene = Scene(problem.arm, problem.obstacles_at(0.0, scale), problem.resolution_rad)
        self.reach = problem.arm.reach + problem.arm.width
        self.moving = [m for m in problem.moving if m.motion is not None]

    def pose(self, t: float) -> None:
        """Put every obstacle at its pose at time t, s."""
        if self.moving:
            self.scene.set_obstacles(self.problem.obstacles_at(t, self.scale))

    def valid_at(self, t: float, q: np.ndarray) -> bool:
        """Whether q is collision-free with the obstacles at time t."""
        self.pose(t)
        return self.scene.is_valid(q)

    def _obstacle_sweep_m(self, t0: float, dt: float) -> float:
        """Bound on how far any obstacle point the arm can touch moves during [t0, t0 + dt], m."""
        return max((m.max_point_speed(t0, dt, self.reach, self.scale) * dt for m in self.moving), default=0.0)

    def sweep(self, t0: float, dt: float, q0: np.ndarray, q1: np.ndarray) -> tuple[float, np.ndarray] | None:
        """The first colliding sample (time, state) of the motion q0 -> q1 during [t0, t0 + dt], or None (q0 at t0
        is assumed checked).

        Screen: if the exact planar clearance c0 at (t0, q0) (:func:`fluidbench.world.geometry.clearance`, FCL's verdict
        outside a 1e-6 m band) exceeds A + B + SCREEN_BAND_M, A and B the interval's largest arm and obstacle point
        displacements, no contact can occur in the interval (a contact at t' pairs an arm point and an obstacle
        point that were at most A + B apart at t0), and FCL is not called; otherwise FCL judges every sample.
        """
        arm_m = _arm_sweep_m(self.problem, q0, q1)
        obstacle_m = self._obstacle_sweep_m(t0, dt)
        obstacles = self.problem.obstacles_at(t0, self.scale)
        if obstacles and float(clearance(self.problem.arm, obstacles, q0)) > arm_m + obstacle_m + SCREEN_BAND_M:
            return None
        n = max(1, math.ceil(max(arm_m, obstacle_m) / self.sample_m))
        for j in range(1, n + 1):
            f = j / n
            q = q0 + f * (q1 - q0)
            if not self.valid_at(t0 + f * dt, q):
                return t0 + f * dt, q
        return None


def recheck_trajectory(problem: Problem, t: np.ndarray, q: np.ndarray, speed_scale: float = 1.0,
                       sample_m: float = SAMPLE_M) -> float | None:
    """Re-judge a recorded trajectory (times s, states rad) with a fresh FCL Scene: the first colliding sample's
    time (s) by the simulator's rule (linear in joint space between entries, 1 mm sampling), or None."""
    judge = Judge(problem, speed_scale, sample_m)
    t, q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
    if not judge.valid_at(float(t[0]), q[0]):
        return float(t[0])
    for i in range(len(t) - 1):
        hit = judge.sweep(float(t[i]), float(t[i + 1] - t[i]), q[i], q[i + 1])
        if hit is not None:
            return hit[0]
    return None
