"""Closed-loop episodes in moving scenes (docs/dynamic.md): the simulator, the policies and one episode's row.

Clock: ticks t_k = k dt (dt = ``[dynamics].period``). At each tick where the policy is free, it is called with
(t_k, q_k, a :class:`Snapshot` of the obstacles' poses and velocities at t_k) and returns a :class:`Command`: a path
to follow at the speed limit, or a joint step repeated every tick until replaced. The simulator clips each joint's
step to max_joint_speed * dt (and to the joint bounds); between ticks the arm moves linearly in joint space while the
obstacles follow their motion.

Latency (docs/dynamic.md): ``none``: a call's command drives the arm over [t_k, t_k+1] (compute is free and
reproducible). ``measured``: a call that takes c s of wall time is delivered L = max(1, ceil(c / dt)) ticks later, at
t_k+L; until then the arm keeps executing its previous command (the rest of its path, or its last step), and the
policy is next called at t_k+L.

Collision (the judge): a Scene of the simulator's own (never the policy's), re-posed with Scene.set_obstacles. Each
tick interval is sampled at n = ceil(D / 1 mm) equal time steps, D the largest distance any point can move in it: arm
points at most sum_i hypot(l_i, w/2) |dtheta_i| (absolute angles: a point of link j moves by the arcs of every link up
to j, each at most its farthest corner's radius times its angle change), obstacle points at most
:meth:`fluidbench.world.motion.Moving.max_point_speed` * dt. The first sample in collision ends the episode (its time).

Outcomes: reached (max-norm goal tolerance, checked at the ticks), collision, timeout (t_k > horizon), error (a policy
exception, with its text; a fluid planner that cannot model the snapshot says "model not applicable: ...").
"""

from __future__ import annotations

import dataclasses
import enum
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from fluidbench.world.geometry import clearance
from fluidbench.world.motion import Dynamics
from fluidbench.world.problem import Problem, Query
from fluidbench.world.obstacles import Obstacle
from fluidbench.world.scene import Scene

SAMPLE_M = 1e-3
"""Sweep sampling: no point of the arm or of an obstacle moves more than this between two samples, m."""
SCREEN_BAND_M = 1e-4
"""An interval whose exact planar clearance bound stays above this (m) is not handed to FCL (the band of the
harness's strict re-check: 100x the band in which geometry and FCL are tested to agree)."""
REACTIVE = "reactive"
"""The `policy` of a fluid preset: the field evaluated at q_k with the snapshot's models, every tick."""
OMPL_POLICIES = ("every-tick", "on-invalid")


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
    (towards the waypoints after the segment nearest to it, :func:`remaining`); or ``step`` (dof,), rad, a joint step per tick repeated until the next command. ``replanned``: this call
    planned anew (counted in `replans`)."""

    path: np.ndarray | None = None
    step: np.ndarray | None = None
    replanned: bool = False

    def __post_init__(self) -> None:
        if (self.path is None) == (self.step is None):
            raise ValueError("a Command has exactly one of path or step")


class Policy(Protocol):
    """A closed-loop controller: ``act`` is called at the ticks where it is free (see the module doc)."""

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


# ----------------------------------------------------------------------------------------------------- policies
BARRIER_RATE = 0.5
"""Safety filter of the reactive fluid step: in one tick a model's distance may shrink by at most this fraction, so
an arm that heads into a model (its front stagnation point) decelerates geometrically instead of entering it."""


def inflated(previous: tuple[float, tuple[Obstacle, ...]] | None, t: float, obstacles: Sequence[Obstacle],
             window_s: float, reach: float) -> tuple[tuple[Obstacle, ...], tuple[float, ...]]:
    """The obstacles of a snapshot at t (s), each grown by how far it may come towards the arm within the next
    ``window_s`` s, as estimated from the previous snapshot (t_prev, obstacles) alone (no velocities are read):
    the speed is the kind's ``approach_speed`` (a wall: its closing speed, the rate at which its offset shrinks, 0
    for a receding or sliding wall, plus its turn rate x (|p| + reach); a box: its centre speed plus its turn rate x
    half diagonal; a disk: its centre speed; a polygon: its centroid speed plus its turn rate x its farthest
    vertex), and the growth that speed x window, by the kind's ``grown`` (a wall moved into the free side, a box's
    sides and a disk's radius grown; a polygon, which has no grown copy, as seen). Returns (grown obstacles, growth
    per obstacle, m). Without a previous snapshot every speed is taken as 0."""
    grown, amounts = [], []
    for i, ob in enumerate(obstacles):
        before = previous[1][i] if previous is not None and previous[0] < t else None
        span = t - previous[0] if before is not None else 1.0
        speed = ob.approach_speed(before, span, reach) if before is not None else 0.0
        grow = speed * window_s
        bigger = ob.grown(grow) if grow != 0.0 else None
        grown.append(ob if bigger is None else bigger)
        amounts.append(grow)
    return tuple(grown), tuple(amounts)


class FluidPolicy:
    """A fluid preset run reactively (docs/dynamic.md, "Fluid presets"). Each call

    1. predicts where the arm is when the command takes effect: ``delayed`` (latency measured) commands act at the
       earliest one tick after the snapshot, by then the command in flight (this policy's previous one) has moved
       the arm, as the simulator executes it; the delay is taken as the one the previous call saw (t - its time,
       in ticks; 1 at the first call);
    2. rebuilds the models (moving scenes only; the update is timed, ``update_s``, and part of the call's compute)
       from the snapshot with every wall moved towards the arm by how far it may come within the delay + one tick,
       its speed estimated from the previous snapshot (:func:`inflated`); boxes as seen (growing them slows their
       grid synthesis, which lengthens the delay and the growth);
    3. from the predicted state takes one step per tick for twice the ticks until the next command is expected
       (2 delay steps: a call can take longer than the previous one; one step with latency none), each along the field's direction (source behind the episode's start, moved by the preset's
       symmetry_break_rad in theta_1, as solve does; sink at the goal), a max-norm step of max_joint_speed * dt
       (straight to the goal once within one step), and commands that polyline as a path (the arm holds at its
       end if the next command is late: a step command would repeat blindly);
    4. filters each step (BARRIER_RATE): the approach to each model is capped (a projection onto the half-spaces
       grad d_i . s >= -rate d_i), and the capped step is verified on the models themselves (d_i at the step's end
       >= (1 - rate) d_i); a step that fails is halved, up to four times, else the arm holds. Models that contain
       the goal are exempt. Inside a (conservative) model the field is undefined: the step then leaves along that
       model's gradient.
    """

    def __init__(self, planner: Any, problem: Problem, query: Query, delayed: bool = False) -> None:
        self.name = REACTIVE
        self.planner, self.problem, self.goal = planner, problem, np.asarray(query.goal, dtype=float)
        self.origin = np.asarray(query.start, dtype=float).copy()
        self.origin[0] += planner.options.symmetry_break_rad
        self.max_step = problem.dynamics.max_step
        self.delayed = delayed
        self.lower, self.upper = np.asarray(problem.bounds.lower), np.asarray(problem.bounds.upper)
        self.reach = problem.arm.reach + problem.arm.width
        self.update_s: list[float] = []
        self.growth_m: list[float] = []
        """The largest obstacle growth of each call, m."""
        self.in_flight: Command | None = None
        self.t_last: float | None = None
        self.previous: tuple[float, tuple[Obstacle, ...]] | None = None

    def predicted(self, t: float, q: np.ndarray) -> tuple[np.ndarray, int]:
        """(the arm's state when this call's command takes effect, the delay in ticks): the simulator's own
        execution (:func:`advance`) of the command in flight, this policy's previous one (none at first: hold)."""
        if not self.delayed:
            return q, 0
        dt = self.problem.dynamics.period
        delay = 1 if self.t_last is None else max(1, round((t - self.t_last) / dt))
        follower = _Follower(len(q))
        if self.in_flight is not None:
            follower.take(self.in_flight, q)
        x = q.copy()
        for _ in range(delay):
            x = advance(follower, x, self.max_step, self.lower, self.upper)
        return x, delay

    def act(self, t: float, q: np.ndarray, snapshot: Snapshot) -> Command:
        x, delay = self.predicted(t, q)
        if self.problem.is_dynamic:
            window = (delay + 1) * self.problem.dynamics.period
            grown, amounts = inflated(self.previous, t, snapshot.obstacles, window, self.reach)
            # walls only: a grown box's grid synthesis is slower (0.1-0.4 s -> 0.4-2.7 s per call measured), so the
            # delay and with it the growth grow further; boxes are modelled as seen
            grown = tuple(g if o.GROWS_BY_MOVING else o for g, o in zip(grown, snapshot.obstacles))
            amounts = tuple(a if o.GROWS_BY_MOVING else 0.0 for a, o in zip(amounts, snapshot.obstacles))
            self.growth_m.append(max(amounts, default=0.0))
            took = self.planner.set_obstacles(grown)
            if self.planner.models is None and any(amounts):  # grown past what a model can represent: as seen
                took += self.planner.set_obstacles(snapshot.obstacles)
            self.update_s.append(took)
        self.previous, self.t_last = (t, snapshot.obstacles), t
        if self.planner.models is None:
            raise PolicyError(f"model not applicable: {self.planner.not_applicable}")
        points = [x]
        guarded = self.planner.distances(self.goal)[0] >= 0.0  # a model holding the goal is not kept out of
        at = self.planner.distances(x)
        for _ in range(2 * delay if delay else 1):  # a step per tick, twice as far as the next command is expected
            step, end = self._step(points[-1], at, guarded)
            if not np.any(step):
                break
            points.append(np.clip(points[-1] + step, self.lower, self.upper))
            if np.array_equal(points[-1], self.goal):
                break
            at = end if end is not None and np.array_equal(points[-1], points[-2] + step) else \
                self.planner.distances(points[-1])
        command = Command(path=np.asarray(points)) if len(points) > 1 else Command(step=np.zeros(len(x)))
        self.in_flight = command
        return command

    def _step(self, x: np.ndarray, at: tuple[np.ndarray, np.ndarray],
              guarded: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
        """The filtered step of one tick from x (the class doc), given the model distances and gradients ``at`` x
        and the models it keeps the arm out of; with the distances and gradients at its end when it computed them."""
        gap = self.goal - x
        if np.max(np.abs(gap)) <= self.max_step:
            return gap, None
        n = len(x)
        dists, grads = at
        if np.any(dists[guarded] < 0.0):  # inside a (conservative) model: leave along its gradient
            inside = int(np.flatnonzero(guarded)[np.argmin(dists[guarded])])
            unit = grads[inside, :n]
        else:
            unit, _ = self.planner.direction(x, self.goal, self.origin)
        norm = np.max(np.abs(unit))
        if norm == 0.0:
            return np.zeros(n), None
        step = unit * (self.max_step / norm)
        if np.any(dists[guarded] < 0.0):
            return step, None
        rate = BARRIER_RATE
        for _ in range(3):  # cyclic projection onto the half-spaces grad d_i . s >= -rate d_i
            moved = False
            for i in np.flatnonzero(guarded & (dists < 2.0 * self.max_step * math.sqrt(n))):
                g = grads[i, :n]
                gg = float(g @ g)
                if gg == 0.0:
                    continue
                short = -rate * dists[i] - float(g @ step)
                if short > 0.0:
                    step = step + short * g / gg
                    moved = True
            if not moved:
                break
        peak = np.max(np.abs(step))
        if peak > self.max_step:
            step *= self.max_step / peak  # shrinking keeps every capped approach (each bound is <= 0)
        floor = (1.0 - rate) * dists[guarded]
        for _ in range(5):  # verified on the models: no model distance shrinks by more than the rate
            end = self.planner.distances(x + step)
            if np.all(end[0][guarded] >= floor):
                return step, end
            step = 0.5 * step
        return np.zeros(n), None


OMPL_MARGIN_M = 0.005
"""Clearance an OMPL policy keeps from moving walls, m: the fluid preset's model margin (FluidOptions.margin_m)."""


class OmplPolicy:
    """An OMPL preset under a replanning policy on the snapshot (its own checker, re-posed every call).

    In a moving scene every call re-poses the planner's obstacles at the snapshot with each wall moved towards the
    arm by ``margin_m`` (default the fluid preset's model margin, 5 mm) + how far it may come within the delay +
    one tick (:func:`inflated`, as the fluid policy grows its models), or by the largest of 1/2, 1/4, 1/8 of that
    which leaves q free (else as seen); ``grow=False``: as seen. Boxes are re-posed as seen (Scene.set_obstacles keeps a box's FCL geometry,
    its size). Without it a shortcut path that grazes a wall in the snapshot (the checker's resolution leaves
    sub-mm dips) is crossed by the wall before the arm has passed.

    every-tick: plan from scratch from q and follow the result. on-invalid: keep the current path while its
    remainder from q passes the planner's own checks on the snapshot; replan when it fails or there is none. A plan
    is what a skilled user does within the budget ``budget_s`` (default the period dt): solve (stopping at the first
    solution) and, with ``shortcut`` (default: every-tick only), shorten the path with OMPL's PathSimplifier
    (:meth:`OmplPlanner.simplify`) for the time left of the budget, measured from the call's start. every-tick needs
    it (each tick's fresh random path makes the arm wander); on-invalid is stronger without it (a path kept for many
    ticks while walls move is better off with the raw path's clearance: 35/36 reached instead of 30/36 on the
    committed family at speed x1, 2, 4; docs/dynamic.md). A plan that fails (no exact solution) commands a stop.
    """

    def __init__(self, planner: Any, problem: Problem, query: Query, mode: str, seed: int,
                 budget_s: float | None = None, shortcut: bool | None = None, delayed: bool = False,
                 grow: bool = True, margin_m: float = OMPL_MARGIN_M) -> None:
        if mode not in OMPL_POLICIES:
            raise ValueError(f"policy must be one of {', '.join(OMPL_POLICIES)}, not {mode!r}")
        self.name = mode
        self.planner, self.problem, self.goal = planner, problem, np.asarray(query.goal, dtype=float)
        self.seed, self.calls = seed, 0
        self.budget_s = problem.dynamics.period if budget_s is None else budget_s
        self.shortcut = mode == "every-tick" if shortcut is None else shortcut
        self.delayed, self.grow, self.margin_m = delayed, grow, margin_m
        self.reach = problem.arm.reach + problem.arm.width
        self.t_last: float | None = None
        self.previous: tuple[float, tuple[Obstacle, ...]] | None = None
        self.path: np.ndarray | None = None
        self.shortcut_s: list[float] = []
        """The simplifier's wall time of each plan that had a solution, s."""

    def act(self, t: float, q: np.ndarray, snapshot: Snapshot) -> Command:
        began = time.perf_counter()
        obstacles = snapshot.obstacles
        if self.grow and self.problem.is_dynamic:
            dt = self.problem.dynamics.period
            delay = (1 if self.t_last is None else max(1, round((t - self.t_last) / dt))) if self.delayed else 0
            _, amounts = inflated(self.previous, t, obstacles, (delay + 1) * dt, self.reach)
            for f in (1.0, 0.5, 0.25, 0.125, 0.0):  # the largest growth that leaves q free
                # walls only: Scene.set_obstacles keeps a box's FCL geometry (its size)
                self.planner.set_obstacles(tuple(o.grown(f * (a + self.margin_m)) if o.GROWS_BY_MOVING else o
                                                 for o, a in zip(obstacles, amounts)))
                if f == 0.0 or self.planner.path_valid(q[None, :]):
                    break
        else:
            self.planner.set_obstacles(obstacles)
        self.previous, self.t_last = (t, snapshot.obstacles), t
        if self.name == "on-invalid" and self.path is not None:
            self.path = np.vstack([q, remaining(self.path, q)])  # trimmed as the arm goes: progress is monotone
            if self.planner.path_valid(self.path):
                return Command(path=self.path)
        from fluidbench.planning.contract import Status

        left = self.budget_s - (time.perf_counter() - began)
        result = self.planner.solve(Query("tick", q, self.goal), max(left, 1e-6), self.seed + self.calls)
        self.calls += 1
        if result.status != Status.EXACT_SOLUTION or result.path is None:
            self.path = None
            return Command(step=np.zeros(len(q)), replanned=True)
        path = np.asarray(result.path, dtype=float)
        if self.shortcut:
            shortened = time.perf_counter()
            path = self.planner.simplify(path, self.budget_s - (shortened - began))
            self.shortcut_s.append(time.perf_counter() - shortened)
        self.path = path
        return Command(path=self.path, replanned=True)


# ---------------------------------------------------------------------------------------------------- simulator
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


class _Follower:
    """The arm's execution of the active command (module doc): one tick's next state from q."""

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


def advance(follower: _Follower, q: np.ndarray, max_step: float, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The arm's state one tick after q under the follower's command: within the joint bounds and the speed limit
    (each joint moves at most max_step), whatever the command."""
    q_next = np.clip(follower.next(q, max_step), lower, upper)
    return q + np.clip(q_next - q, -max_step, max_step)


def _arm_sweep_m(problem: Problem, q0: np.ndarray, q1: np.ndarray) -> float:
    """Bound on how far any arm point moves along the linear joint motion q0 -> q1, m (module doc)."""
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


def snapshot(problem: Problem, t: float, scale: float) -> Snapshot:
    """The scene at time t (s) as a policy sees it."""
    return Snapshot(t, problem.obstacles_at(t, scale), tuple(m.velocity(t, scale) for m in problem.moving))


def simulate(problem: Problem, query: Query, policy: Policy, options: EpisodeOptions = EpisodeOptions(),
             dynamics: Dynamics | None = None) -> Episode:
    """Run one episode of ``policy`` from query.start to query.goal (module doc); never raises for a policy error."""
    dyn = dynamics or problem.dynamics
    dt, max_step, scale = dyn.period, dyn.max_step, options.speed_scale
    lower, upper = np.asarray(problem.bounds.lower), np.asarray(problem.bounds.upper)
    goal = np.asarray(query.goal, dtype=float)
    judge = Judge(problem, scale, options.sample_m)
    q = np.asarray(query.start, dtype=float).copy()
    ts, qs = [0.0], [q.copy()]
    follower = _Follower(len(q))
    pending: tuple[int, Command] | None = None
    compute: list[float] = []
    compute_cpu: list[float] = []
    calls: list[tuple[int, int]] = []
    replans = 0
    k = 0

    def done(outcome: Outcome, message: str = "", t_goal: float = math.nan, t_hit: float = math.nan) -> Episode:
        return Episode(outcome, message, ts[-1], t_goal, t_hit, np.asarray(ts), np.asarray(qs), tuple(compute),
                       replans, tuple(calls), tuple(compute_cpu))

    if not judge.valid_at(0.0, q):
        return done(Outcome.COLLISION, "the start is in collision at t = 0", t_hit=0.0)
    while True:
        t = k * dt
        if np.max(np.abs(q - goal)) <= dyn.goal_tolerance:
            return done(Outcome.REACHED, t_goal=t)
        if t > dyn.horizon + 1e-9 * dt:
            return done(Outcome.TIMEOUT, f"not at the goal after the horizon of {dyn.horizon:g} s")
        if pending is not None and pending[0] == k:
            follower.take(pending[1], q)
            pending = None
        if pending is None:
            view = snapshot(problem, t, scale)
            began, began_cpu = time.perf_counter(), time.thread_time()
            try:
                command = policy.act(t, q.copy(), view)
            except Exception as error:  # noqa: BLE001 - a failing policy ends its episode, not the suite
                compute.append(time.perf_counter() - began)
                compute_cpu.append(time.thread_time() - began_cpu)
                text = str(error) if isinstance(error, PolicyError) else f"{type(error).__name__}: {error}"
                return done(Outcome.ERROR, text)
            c = time.perf_counter() - began
            compute.append(c)
            compute_cpu.append(time.thread_time() - began_cpu)
            replans += int(command.replanned)
            if options.latency == Latency.NONE:
                follower.take(command, q)
                calls.append((k, k))
            else:
                delay = max(1, math.ceil(c / dt))  # docs/dynamic.md: ceil(c / dt) ticks late, at least 1
                pending = (k + delay, command)
                calls.append((k, k + delay))
        q_next = advance(follower, q, max_step, lower, upper)
        hit = judge.sweep(t, dt, q, q_next)
        if hit is not None:
            ts.append(hit[0])
            qs.append(hit[1])
            return done(Outcome.COLLISION, f"collision at t = {hit[0]:.4f} s", t_hit=hit[0])
        q = q_next
        k += 1
        ts.append(k * dt)
        qs.append(q.copy())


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


def private_problem(problem: Problem) -> Problem:
    """A copy of the problem with a Scene of its own (a policy re-poses its scene; the caller's stays as loaded)."""
    return dataclasses.replace(problem, scene=Scene(problem.arm, problem.obstacles, problem.resolution_rad))


def percentile(values: Sequence[float], q: float) -> float:
    """The q-th percentile (numpy's linear rule) of values, NaN if empty."""
    return float(np.percentile(values, q)) if len(values) else math.nan
