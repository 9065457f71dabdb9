"""Moving obstacles: the `motion` table of an obstacle, its pose at a time, speed bounds, and the `[dynamics]` table.

Schema: docs/dynamic.md ("Moving obstacles"). Times in s, lengths in m, angles in rad.

A motion is a displacement (dx, dy, dyaw) of the obstacle's declared pose as a function of the *motion time*
tau = speed_scale * t. Scaling time this way is exactly what the speed scale of docs/dynamic.md means: it multiplies
linear velocities and yaw rates (p0 + v (s t)), the oscillation frequency (sin(2 pi (s t) / T + phase)) and
compresses waypoint times (the point reached at time t_i is reached at t_i / s); velocities are s p'(s t).
Each kind says what moves (its ``anchor`` and ``moved``, fluidbench.world.obstacles): a box's or a disk's centre
moves and a box turns about its centre; a wall's point moves and its normal turns about that point; a polygon's
centroid moves and its vertices turn about it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Union

import numpy as np

from fluidbench.world.obstacles import Obstacle

__all__ = ["Linear", "Oscillate", "Waypoints", "Motion", "Moving", "Dynamics", "MOTION_TYPES", "base_clearance",
           "base_covered", "BASE_CHECK_STEP_M"]

MOTION_TYPES = ("linear", "oscillate", "waypoints")
BASE_CHECK_STEP_M = 5e-4
"""The base-coverage check samples time so that the base's clearance changes by at most this between samples, m,
and rejects any sample with clearance <= half of it: no coverage between samples can be missed (conservative)."""


@dataclass(frozen=True)
class Linear:
    """p0 + velocity tau (m/s); the obstacle turns at yaw_rate (rad/s)."""

    velocity: tuple[float, float]
    yaw_rate: float = 0.0

    def offset(self, tau: np.ndarray | float) -> tuple[Any, Any, Any]:
        """(dx, dy, dyaw) at motion time tau (s, a float or an array): m, m, rad."""
        return self.velocity[0] * tau, self.velocity[1] * tau, self.yaw_rate * tau

    def rate(self, tau: float) -> tuple[float, float, float]:
        """d(dx, dy, dyaw)/dtau at tau: m/s, m/s, rad/s (unscaled)."""
        return self.velocity[0], self.velocity[1], self.yaw_rate

    def max_speed(self) -> float:
        """Largest translational speed over all tau, m/s (unscaled)."""
        return math.hypot(*self.velocity)

    def max_yaw_rate(self) -> float:
        """Largest |yaw rate| over all tau, rad/s (unscaled)."""
        return abs(self.yaw_rate)

    def max_displacement(self, tau_max: float) -> float:
        """Largest |(dx, dy)| over tau in [0, tau_max], m."""
        return self.max_speed() * tau_max


@dataclass(frozen=True)
class Oscillate:
    """p0 + amplitude axis_hat sin(2 pi tau / period + phase): m, s, rad; no rotation."""

    axis: tuple[float, float]
    amplitude: float
    period: float
    phase: float = 0.0

    @property
    def unit_axis(self) -> tuple[float, float]:
        """axis / |axis|."""
        n = math.hypot(*self.axis)
        return self.axis[0] / n, self.axis[1] / n

    def offset(self, tau: np.ndarray | float) -> tuple[Any, Any, Any]:
        """(dx, dy, dyaw) at motion time tau (s, a float or an array): m, m, rad."""
        a = self.amplitude * np.sin(2.0 * math.pi * tau / self.period + self.phase)
        ux, uy = self.unit_axis
        return a * ux, a * uy, 0.0 * tau

    def rate(self, tau: float) -> tuple[float, float, float]:
        """d(dx, dy, dyaw)/dtau at tau: m/s, m/s, rad/s (unscaled)."""
        w = 2.0 * math.pi / self.period
        a = self.amplitude * w * math.cos(w * tau + self.phase)
        ux, uy = self.unit_axis
        return a * ux, a * uy, 0.0

    def max_speed(self) -> float:
        """amplitude * 2 pi / period, m/s (unscaled)."""
        return abs(self.amplitude) * 2.0 * math.pi / self.period

    def max_yaw_rate(self) -> float:
        """0: an oscillation does not turn the obstacle."""
        return 0.0

    def max_displacement(self, tau_max: float) -> float:
        """|amplitude|, m (the offset from the declared pose; a phase shifts the t = 0 pose within it)."""
        return abs(self.amplitude)


@dataclass(frozen=True)
class Waypoints:
    """Piecewise-linear through points (m) at times (s, strictly increasing, first 0); held after the last time.

    points[0] is the obstacle's declared anchor (its kind's ``anchor``), so the offsets are points - points[0].
    """

    times: tuple[float, ...]
    points: tuple[tuple[float, float], ...]

    @functools.cached_property
    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """times (s), and the x and y offsets of the points from points[0] (m), built once."""
        t = np.asarray(self.times, dtype=float)
        p = np.asarray(self.points, dtype=float) - np.asarray(self.points[0], dtype=float)
        return t, np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])

    def offset(self, tau: np.ndarray | float) -> tuple[Any, Any, Any]:
        """(dx, dy, dyaw) at motion time tau (s, a float or an array): m, m, rad (np.interp holds the end values
        outside the times)."""
        t, px, py = self._arrays
        return np.interp(tau, t, px), np.interp(tau, t, py), 0.0 * tau

    def rate(self, tau: float) -> tuple[float, float, float]:
        """The velocity of the segment holding tau (the later one at a waypoint), m/s; 0 before 0 and after the end."""
        t, px, py = self._arrays
        if tau < 0.0 or tau >= t[-1]:
            return 0.0, 0.0, 0.0
        i = int(np.searchsorted(t, tau, side="right")) - 1
        dt = t[i + 1] - t[i]
        return float((px[i + 1] - px[i]) / dt), float((py[i + 1] - py[i]) / dt), 0.0

    def max_speed(self) -> float:
        """The fastest segment's speed, m/s (unscaled)."""
        t, px, py = self._arrays
        return float(np.max(np.hypot(np.diff(px), np.diff(py)) / np.diff(t)))

    def max_yaw_rate(self) -> float:
        """0: waypoints do not turn the obstacle."""
        return 0.0

    def max_displacement(self, tau_max: float) -> float:
        """Largest |points[i] - points[0]|, m."""
        _, px, py = self._arrays
        return float(np.max(np.hypot(px, py)))


Motion = Union[Linear, Oscillate, Waypoints]


@dataclass(frozen=True)
class Moving:
    """An obstacle as declared (its pose at motion time 0 before any oscillation phase) and its motion (or None)."""

    obstacle: Obstacle
    motion: Motion | None = None

    def at(self, t: float, scale: float = 1.0) -> Obstacle:
        """The obstacle's pose at time t (s) with speed scale `scale` (its kind's ``moved``)."""
        if self.motion is None:
            return self.obstacle
        dx, dy, dyaw = (float(v) for v in self.motion.offset(scale * t))
        return self.obstacle.moved(dx, dy, dyaw)

    def velocity(self, t: float, scale: float = 1.0) -> tuple[float, float, float]:
        """(vx, vy, yaw rate) of the obstacle's anchor at time t: m/s, m/s, rad/s."""
        if self.motion is None:
            return 0.0, 0.0, 0.0
        vx, vy, w = self.motion.rate(scale * t)
        return scale * vx, scale * vy, scale * w

    def speed_bounds(self, scale: float = 1.0) -> tuple[float, float]:
        """(max translational speed of the centre/point, m/s; max |yaw rate|, rad/s) at any time."""
        if self.motion is None:
            return 0.0, 0.0
        return scale * self.motion.max_speed(), scale * self.motion.max_yaw_rate()

    def max_point_speed(self, t: float, dt: float, reach: float, scale: float = 1.0) -> float:
        """Bound on the speed of every obstacle point the arm can touch during [t, t + dt], m/s.

        A rigid motion moves a point x at |v + omega x (x - p)| <= |v| + |omega| |x - p|, p the anchor; the kind
        bounds |x - p| (``turn_radius``: a box's half diagonal; for a wall only points within the arm's `reach` (m)
        of the base matter, |x - p| <= |p| + reach, with |p| over the interval <= |p(t)| + |v|max dt).
        """
        v, w = self.speed_bounds(scale)
        if v == 0.0 and w == 0.0:
            return 0.0
        return v + w * self.at(t, scale).turn_radius(reach, v * dt)


def base_clearance(obstacle: Obstacle) -> float:
    """Signed distance of the base (origin) from the obstacle, m: > 0 outside, <= 0 covered."""
    zero = np.zeros(1)
    return float(obstacle.base_clearances(zero, zero, zero)[0])


def base_covered(moving: Moving, horizon: float, scale: float = 1.0) -> float | None:
    """The first sampled time (s) in [0, horizon] at which the obstacle may cover the base, or None.

    The base's clearance changes at most at L = |v|max + |omega|max * (|p0| + max displacement) m/s (the anchor p
    is within |p0| + max displacement of the base, and the origin's coordinates in the obstacle frame move at
    |v| + |omega| |p|). Time is sampled every BASE_CHECK_STEP_M / L s; a sample with clearance <=
    BASE_CHECK_STEP_M / 2 is reported, so a coverage between two samples cannot be missed (an obstacle that only
    comes within 0.25 mm of the base is reported too).
    """
    if moving.motion is None:
        return 0.0 if base_clearance(moving.obstacle) <= 0.0 else None
    ob = moving.obstacle
    v, w = moving.speed_bounds(scale)
    lipschitz = v + w * (math.hypot(*ob.anchor) + moving.motion.max_displacement(scale * horizon))
    steps = 1 if lipschitz == 0.0 else max(1, math.ceil(horizon * lipschitz / BASE_CHECK_STEP_M))
    times = np.linspace(0.0, horizon, steps + 1)
    dx, dy, dyaw = moving.motion.offset(scale * times)
    clearance = ob.base_clearances(dx, dy, dyaw)
    bad = np.flatnonzero(clearance <= 0.5 * BASE_CHECK_STEP_M)
    return float(times[bad[0]]) if len(bad) else None


@dataclass(frozen=True)
class Dynamics:
    """The `[dynamics]` table: control period dt (s), joint speed limit (rad/s, every joint: max-norm step <=
    max_joint_speed * dt), horizon (s; not at the goal by then = timeout), goal tolerance (rad, max-norm)."""

    period: float = 0.01
    max_joint_speed: float = 1.0
    horizon: float = 20.0
    goal_tolerance: float = 0.02

    def __post_init__(self) -> None:
        for name in ("period", "max_joint_speed", "horizon", "goal_tolerance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: must be a finite number > 0, not {value!r}")

    @property
    def max_step(self) -> float:
        """The largest joint step of one tick, rad (max-norm): max_joint_speed * period."""
        return self.max_joint_speed * self.period
