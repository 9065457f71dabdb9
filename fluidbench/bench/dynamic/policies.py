"""The policies of an episode (the package doc, fluidbench.bench.dynamic): a fluid preset run reactively and an
OMPL preset under a replanning policy, both seeing the obstacles grown by how far they may come (:func:`inflated`)."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from fluidbench.bench.dynamic.episode import Command, Follower, PolicyError, Snapshot, advance, remaining
from fluidbench.world.obstacles import Obstacle
from fluidbench.world.problem import Problem, Query

REACTIVE = "reactive"
"""The `policy` of a fluid preset: the field evaluated at q_k with the snapshot's models, every tick."""
OMPL_POLICIES = ("every-tick", "on-invalid")
"""The replanning policies of an OMPL preset (the `policy` column; :class:`OmplPolicy`)."""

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
    3. from the predicted state takes one step per tick for twice the ticks until the next command is expected (2 delay
       steps: a call can take longer than the previous one; one step with latency none), each along the field's
       direction (source behind the episode's start, moved by the preset's symmetry_break_rad in theta_1, as solve does;
       sink at the goal), a max-norm step of max_joint_speed * dt (straight to the goal once within one step), and
       commands that polyline as a path (the arm holds at its end if the next command is late: a step command would
       repeat blindly);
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
        follower = Follower(len(q))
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

    In a moving scene every call re-poses the planner's obstacles at the snapshot with each wall moved towards the arm
    by ``margin_m`` (default the fluid preset's model margin, 5 mm) + how far it may come within the delay + one tick
    (:func:`inflated`, as the fluid policy grows its models), or by the largest of 1/2, 1/4, 1/8 of that which leaves q
    free (else as seen); ``grow=False``: as seen. Boxes are re-posed as seen (Scene.set_obstacles keeps a box's FCL
    geometry, its size). Without it a shortcut path that grazes a wall in the snapshot (the checker's resolution leaves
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
