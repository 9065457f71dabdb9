"""The episode loop (the package doc, fluidbench.bench.dynamic, "Clock" and "Latency"): a policy called at the
ticks where it is free, its commands executed under the speed limit, every interval judged."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from fluidbench.bench.dynamic.episode import (
    Command,
    Episode,
    EpisodeOptions,
    Follower,
    Latency,
    Outcome,
    Policy,
    PolicyError,
    Snapshot,
    advance,
)
from fluidbench.bench.dynamic.judge import Judge
from fluidbench.world.motion import Dynamics
from fluidbench.world.problem import Problem, Query
from fluidbench.world.scene import Scene

def snapshot(problem: Problem, t: float, scale: float) -> Snapshot:
    """The scene at time t (s) as a policy sees it."""
    return Snapshot(t, problem.obstacles_at(t, scale), tuple(m.velocity(t, scale) for m in problem.moving))


def simulate(problem: Problem, query: Query, policy: Policy, options: EpisodeOptions = EpisodeOptions(),
             dynamics: Dynamics | None = None) -> Episode:
    """Run one episode of ``policy`` from query.start to query.goal (the package doc); never raises for a policy
    error."""
    dyn = dynamics or problem.dynamics
    dt, max_step, scale = dyn.period, dyn.max_step, options.speed_scale
    lower, upper = np.asarray(problem.bounds.lower), np.asarray(problem.bounds.upper)
    goal = np.asarray(query.goal, dtype=float)
    judge = Judge(problem, scale, options.sample_m)
    q = np.asarray(query.start, dtype=float).copy()
    ts, qs = [0.0], [q.copy()]
    follower = Follower(len(q))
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


def private_problem(problem: Problem) -> Problem:
    """A copy of the problem with a Scene of its own (a policy re-poses its scene; the caller's stays as loaded)."""
    return dataclasses.replace(problem, scene=Scene(problem.arm, problem.obstacles, problem.resolution_rad))
