"""What an episode is made of (the package doc, fluidbench.bench.dynamic): its options, what a policy sees and
commands, how the arm executes a command tick by tick, and the episode's result."""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from fluidbench.world.obstacles import Obstacle

SAMPLE_M = 1e-3
"""Sweep sampling: no point of the arm or of an obstacle moves more than this between two samples, m."""


class Outcome(str, enum.Enum):
    """How an episode ended (the `outcome` column)."""

    REACHED = "reached"
    COLLISION = "collision"
    TIMEOUT = "timeout"
    ERROR = "error"


class Latency(str, enum.Enum):
    """When a policy's command takes effect (the `latency` column)."""

    NONE = "none"
    MEASURED = "measured"


class PolicyError(RuntimeError):
    """A policy cannot act (e.g. "model not applicable: ..."): the episode ends with outcome error and this text."""


@dataclass(frozen=True)
class EpisodeOptions:
    """How an episode is simulated: latency, speed scale (multiplies every obstacle's speed), sweep sampling (m)."""

    latency: Latency = Latency.MEASURED
    speed_scale: float = 1.0
    sample_m: float = SAMPLE_M

    def __post_init__(self) -> None:
        object.__setattr__(self, "latency", Latency(self.latency))
        for name in ("speed_scale", "sample_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: must be a finite number > 0, not {value!r}")


@dataclass(frozen=True)
class Snapshot:
    """What a policy sees at time t (s): every obstacle's pose and (vx, vy, yaw rate) in m/s, m/s, rad/s."""

    t: float
    obstacles: tuple[Obstacle, ...]
    velocities: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True)
class Command:
    """A policy's command: ``path`` (n, dof) waypoints, rad, followed at the speed limit from the arm's position
    (towards the waypoints after the segment nearest to it, :func:`remaining`); or ``step`` (dof,), rad, a joint
    step per tick repeated until the next command. ``replanned``: this call planned anew (counted in `replans`)."""

    path: np.ndarray | None = None
    step: np.ndarray | None = None
    replanned: bool = False

    def __post_init__(self) -> None:
        if (self.path is None) == (self.step is None):
            raise ValueError("a Command has exactly one of path or step")


class Policy(Protocol):
    """A closed-loop controller: ``act`` is called at the ticks where it is free (the package doc, "Clock")."""

    name: str

    def act(self, t: float, q: np.ndarray, snapshot: Snapshot) -> Command: ...


def remaining(path: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The waypoints of ``path`` still ahead of q, rad: those after the segment nearest to q (Euclidean distance to
    the segment; the first such segment). A one-waypoint path is returned as it is."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return path
    a, d = path[:-1], np.diff(path, axis=0)
    u = np.clip(np.einsum("ij,ij->i", q - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0.0, 1.0)
    gap = np.linalg.norm(a + u[:, None] * d - q, axis=1)
    return path[int(np.argmin(gap)) + 1:]


@dataclass(frozen=True)
class Episode:
    """One episode's result: outcome, message, times (s), the trajectory (t: (k,), q: (k, dof), rad; every tick,
    a collision's first colliding sample last) and the compute time of every policy call (s)."""

    outcome: Outcome
    message: str
    sim_time_s: float
    time_to_goal_s: float
    collision_time_s: float
    t: np.ndarray
    q: np.ndarray
    compute_s: tuple[float, ...]
    replans: int
    calls: tuple[tuple[int, int], ...] = field(default=())
    """(tick called, tick its command took effect) per policy call."""
    compute_cpu_s: tuple[float, ...] = field(default=())
    """The CPU time (this thread's) of every policy call, s: compute_s without the waits of a preempted process."""


class Follower:
    """The arm's execution of the active command (the package doc, "Clock"): one tick's next state from q."""

    def __init__(self, dof: int) -> None:
        self.path: list[np.ndarray] = []
        self.step = np.zeros(dof)

    def take(self, command: Command, q: np.ndarray) -> None:
        if command.path is not None:
            self.path, self.step = list(remaining(command.path, q)), np.zeros(len(q))  # [] at its end: hold
        else:
            self.path, self.step = [], np.asarray(command.step, dtype=float)

    def next(self, q: np.ndarray, max_step: float) -> np.ndarray:
        if not self.path:
            return q + np.clip(self.step, -max_step, max_step)  # clip each joint's step (docs/dynamic.md)
        budget, x = max_step, q.copy()
        while self.path and budget > 0.0:  # along the waypoints, max-norm distance budget
            w = self.path[0]
            d = float(np.max(np.abs(w - x)))
            if d <= budget:
                x, budget = w.copy(), budget - d
                self.path.pop(0)
            else:
                x = x + (w - x) * (budget / d)
                budget = 0.0
        return x


def advance(follower: Follower, q: np.ndarray, max_step: float, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The arm's state one tick after q under the follower's command: within the joint bounds and the speed limit
    (each joint moves at most max_step), whatever the command."""
    q_next = np.clip(follower.next(q, max_step), lower, upper)
    return q + np.clip(q_next - q, -max_step, max_step)


def percentile(values: Sequence[float], q: float) -> float:
    """The q-th percentile (numpy's linear rule) of values, NaN if empty."""
    return float(np.percentile(values, q)) if len(values) else math.nan
