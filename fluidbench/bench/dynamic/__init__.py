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

The package, by job: :mod:`~fluidbench.bench.dynamic.episode` (options, snapshots, commands, the arm's execution of a
command, the episode's result), :mod:`~fluidbench.bench.dynamic.judge` (the collision judge and the trajectory
re-check), :mod:`~fluidbench.bench.dynamic.simulator` (the episode loop), :mod:`~fluidbench.bench.dynamic.policies`
(the reactive fluid policy and the OMPL replanning policies). Every name is imported from here.
"""

from __future__ import annotations

from fluidbench.bench.dynamic.episode import (
    SAMPLE_M,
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
    percentile,
    remaining,
)
from fluidbench.bench.dynamic.judge import SCREEN_BAND_M, Judge, recheck_trajectory
from fluidbench.bench.dynamic.policies import (
    BARRIER_RATE,
    OMPL_MARGIN_M,
    OMPL_POLICIES,
    REACTIVE,
    FluidPolicy,
    OmplPolicy,
    inflated,
)
from fluidbench.bench.dynamic.simulator import private_problem, simulate, snapshot

__all__ = [
    "BARRIER_RATE",
    "Command",
    "Episode",
    "EpisodeOptions",
    "FluidPolicy",
    "Follower",
    "Judge",
    "Latency",
    "OMPL_MARGIN_M",
    "OMPL_POLICIES",
    "OmplPolicy",
    "Outcome",
    "Policy",
    "PolicyError",
    "REACTIVE",
    "SAMPLE_M",
    "SCREEN_BAND_M",
    "Snapshot",
    "advance",
    "inflated",
    "percentile",
    "private_problem",
    "recheck_trajectory",
    "remaining",
    "simulate",
    "snapshot",
]
