"""Episodes (fluidbench.bench.dynamic) against independent truth: analytic collision times, the speed limit on every tick,
a static problem reached by the fluid preset, a re-check with freshly built FCL scenes, latency, and errors."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from fluidbench.bench.dynamic import (
    Command,
    EpisodeOptions,
    FluidPolicy,
    Outcome,
    private_problem,
    recheck_trajectory,
    simulate,
)
from fluidbench.planning.registry import resolve_presets
from fluidbench.world.problem import load_problem, parse_problem
from fluidbench.world.scene import Scene
from tests import ROOT

NONE = EpisodeOptions(latency="none")


class Hold:
    """Holds still (zero step) every tick."""

    name = "hold"

    def act(self, t, q, snapshot):
        return Command(step=np.zeros(len(q)))


class Constant:
    """Commands the same step every tick, after sleeping `sleep` s (a known compute time)."""

    name = "constant"

    def __init__(self, step, sleep=0.0):
        self.step, self.sleep, self.called = np.asarray(step, float), sleep, []

    def act(self, t, q, snapshot):
        self.called.append(t)
        if self.sleep:
            time.sleep(self.sleep)
        return Command(step=self.step)


def _problem(obstacle: dict, horizon: float = 20.0) -> object:
    """The arm starts along +x (links over x in [0, 3], half width 0.02 m); the goal points slightly down."""
    return parse_problem({
        "name": "drive", "arm": {"links": [1.0, 1.0, 1.0]}, "obstacles": [obstacle],
        "dynamics": {"horizon": horizon},
        "queries": [{"name": "q", "start": [0.0, 0.0, 0.0], "goal": [-0.3, -0.3, -0.3]}],
    })


def test_box_driven_into_a_still_arm_collides_at_the_analytic_time():
    # arm along +x (links x in [0, 3], half width 0.02 m); box bottom face at y = 1 - 0.1 - 0.25 t reaches
    # y = 0.02 at t = 0.88 / 0.25 = 3.52 s; samples are <= 1 mm / 0.25 m/s = 4 ms apart
    p = _problem({"type": "box", "center": [1.5, 1.0], "size": [0.2, 0.2],
                  "motion": {"type": "linear", "velocity": [0.0, -0.25]}})
    ep = simulate(p, p.queries[0], Hold(), NONE)
    assert ep.outcome == Outcome.COLLISION
    assert 3.52 - 1e-9 <= ep.collision_time_s <= 3.52 + 1e-3 / 0.25 + 1e-9
    assert ep.sim_time_s == ep.collision_time_s and math.isnan(ep.time_to_goal_s)


def test_wall_driven_into_a_still_arm_collides_at_the_analytic_time():
    # the line y = 1.5 - 0.5 t reaches the link's top face y = 0.02 at t = 2.96 s (horizon 2.99 s: the base is
    # never covered); wall points within reach move at 0.5 m/s: samples <= 2 ms apart
    p = _problem({"type": "wall", "point": [0.0, 1.5], "normal": [0.0, -1.0],
                  "motion": {"type": "linear", "velocity": [0.0, -0.5]}}, horizon=2.99)
    ep = simulate(p, p.queries[0], Hold(), NONE)
    assert ep.outcome == Outcome.COLLISION
    assert 2.96 - 1e-9 <= ep.collision_time_s <= 2.96 + 1e-3 / 0.5 + 1e-9


def test_turning_box_hits_at_the_bisected_time():
    # a 1.0 x 0.1 box centred (2, 0.5) turning about its centre at 0.5 rad/s from yaw 0: its lowest corner,
    # y = 0.5 - 0.5 sin a - 0.05 cos a, reaches the link's top face y = 0.02 near a = 1.02 rad; the truth is found
    # by bisection with a freshly built Scene per time (independent of the episode's sampling rule)
    p = _problem({"type": "box", "center": [2.0, 0.5], "size": [1.0, 0.1],
                  "motion": {"type": "linear", "velocity": [0.0, 0.0], "yaw_rate": 0.5}}, horizon=4.0)
    ep = simulate(p, p.queries[0], Hold(), NONE)
    assert ep.outcome == Outcome.COLLISION
    q = np.zeros(3)

    def hit(t):
        return not Scene(p.arm, p.obstacles_at(t)).is_valid(q)

    lo, hi = 0.0, ep.collision_time_s
    assert hit(hi) and not hit(lo)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if hit(mid) else (mid, hi)
    a = 0.5 * hi  # the bisected contact angle satisfies the corner equation
    assert 0.5 - 0.5 * math.sin(a) - 0.05 * math.cos(a) == pytest.approx(0.02, abs=1e-6)
    # corner speed <= 0.5 rad/s * half diagonal: the sampled time is at most 1 mm / that late
    assert hi - 1e-9 <= ep.collision_time_s <= hi + 1e-3 / (0.5 * math.hypot(0.5, 0.05)) + 1e-9


@pytest.fixture(scope="module")
def paper_episode():
    p = private_problem(load_problem(ROOT / "problems" / "paper_walls.toml"))
    planner = resolve_presets(["fluid"])[0].build()
    planner.setup(p)
    query = p.query("paper")
    return p, simulate(p, query, FluidPolicy(planner, p, query), NONE)


def test_static_problem_as_an_episode_reaches_the_goal_within_the_speed_limit(paper_episode):
    p, ep = paper_episode
    assert ep.outcome == Outcome.REACHED and ep.time_to_goal_s == ep.sim_time_s
    assert np.max(np.abs(ep.q[-1] - p.query("paper").goal)) <= p.dynamics.goal_tolerance
    steps = np.max(np.abs(np.diff(ep.q, axis=0)), axis=1)
    assert np.all(steps <= p.dynamics.max_step + 1e-12)
    assert np.allclose(np.diff(ep.t), p.dynamics.period)
    # a lower bound: every joint must travel pi rad at <= 1 rad/s
    assert ep.time_to_goal_s >= math.pi / p.dynamics.max_joint_speed - p.dynamics.goal_tolerance


def test_commands_beyond_the_speed_limit_are_clipped_per_joint():
    p = _problem({"type": "wall", "point": [-2.0, 0.0], "normal": [1.0, 0.0]}, horizon=0.2)
    ep = simulate(p, p.queries[0], Constant([5.0, -0.003, 0.0]), NONE)
    steps = np.diff(ep.q, axis=0)
    assert np.allclose(steps[:, 0], p.dynamics.max_step) and np.allclose(steps[:, 1], -0.003)


def _fresh_recheck(p, t, q, per_tick=20):
    """Independent re-check: a freshly built Scene at every sample time, per_tick uniform samples per interval."""
    first = None
    for i in range(len(t) - 1):
        for j in range(1, per_tick + 1):
            f = j / per_tick
            s = t[i] + f * (t[i + 1] - t[i])
            if not Scene(p.arm, p.obstacles_at(s)).is_valid(q[i] + f * (q[i + 1] - q[i])):
                return s
    return first


def test_recorded_trajectories_agree_with_fresh_scenes(paper_episode):
    p, ep = paper_episode
    assert recheck_trajectory(p, ep.t, ep.q) is None
    scene = Scene(p.arm, p.obstacles)  # static: one fresh scene, 30 samples per tick (<= 1 mm for 3 m of arm)
    for i in range(len(ep.t) - 1):
        for f in np.linspace(0, 1, 31)[1:]:
            assert scene.is_valid(ep.q[i] + f * (ep.q[i + 1] - ep.q[i]))
    moving = _problem({"type": "box", "center": [1.5, 1.0], "size": [0.2, 0.2],
                       "motion": {"type": "linear", "velocity": [0.0, -0.25]}})
    hit = simulate(moving, moving.queries[0], Constant([0.0, 0.002, -0.002]), NONE)
    assert hit.outcome == Outcome.COLLISION
    fresh = _fresh_recheck(moving, hit.t, hit.q)
    assert fresh is not None and abs(fresh - hit.collision_time_s) <= 1e-3 / 0.25
    assert recheck_trajectory(moving, hit.t, hit.q) == pytest.approx(hit.collision_time_s)


def test_measured_latency_delivers_ceil_c_over_dt_ticks_late():
    p = _problem({"type": "wall", "point": [-2.0, 0.0], "normal": [1.0, 0.0]}, horizon=0.3)
    policy = Constant([0.01, 0.0, 0.0], sleep=0.025)  # 2.5 periods of 0.01 s
    ep = simulate(p, p.queries[0], policy, EpisodeOptions(latency="measured"))
    dt = p.dynamics.period
    delays = [deliver - called for called, deliver in ep.calls]
    assert delays == [max(1, math.ceil(c / dt)) for c in ep.compute_s] and min(delays) >= 3
    # not called again before the previous call was delivered
    assert [round(t / dt) for t in policy.called] == [called for called, _ in ep.calls]
    assert all(b == c for (_, b), (c, _) in zip(ep.calls, ep.calls[1:]))
    first = ep.calls[0][1]  # until the first command arrives the arm holds still (its previous command: none)
    assert np.all(ep.q[: first + 1] == ep.q[0]) and ep.q[first + 1][0] == pytest.approx(ep.q[0][0] + 0.01)
    immediate = simulate(p, p.queries[0], Constant([0.01, 0.0, 0.0]), NONE)
    assert immediate.q[1][0] == pytest.approx(immediate.q[0][0] + 0.01) and len(immediate.calls) == len(immediate.t) - 1


def test_policy_errors_end_the_episode_with_their_text():
    class Broken:
        name = "broken"

        def act(self, t, q, snapshot):
            raise RuntimeError("no plan today")

    p = _problem({"type": "wall", "point": [-2.0, 0.0], "normal": [1.0, 0.0]}, horizon=0.2)
    ep = simulate(p, p.queries[0], Broken(), NONE)
    assert ep.outcome == Outcome.ERROR and ep.message == "RuntimeError: no plan today"
    # a wall closing in until link 1 can reach it: the paper preset's wall model no longer exists (the fluid preset
    # models link 1's reach as a slab of theta_1 since issue 9, docs/design.md item 8)
    closing = parse_problem({
        "name": "closing", "arm": {"links": [1.0, 1.0, 1.0]},
        "obstacles": [{"type": "wall", "point": [1.6, 0.0], "normal": [-1.0, 0.0],
                       "motion": {"type": "waypoints", "times": [0.0, 0.5], "points": [[1.6, 0.0], [0.9, 0.0]]}}],
        "dynamics": {"horizon": 1.0},
        "queries": [{"name": "q", "start": [-1.5708, -1.5708, -1.5708], "goal": [1.4, 1.4, 1.4]}],
    })
    p = private_problem(closing)
    planner = resolve_presets(["fluid_paper"])[0].build()
    planner.setup(p)
    ep = simulate(p, p.queries[0], FluidPolicy(planner, p, p.queries[0]), NONE)
    assert ep.outcome == Outcome.ERROR and ep.message.startswith("model not applicable: ")


# ------------------------------------------------------------------ the reactive fluid policy under latency (docs)
def _fluid_episode(p, latency, record=None):
    p = private_problem(p)
    planner = resolve_presets(["fluid"])[0].build()
    planner.setup(p)
    query = p.queries[0]
    policy = FluidPolicy(planner, p, query, delayed=latency == "measured")
    if record is not None:
        act = policy.act

        def recorded(t, q, snapshot):
            x, delay = policy.predicted(t, q)
            record.append((t, x.copy(), delay))
            return act(t, q, snapshot)

        policy.act = recorded
    return simulate(p, query, policy, EpisodeOptions(latency=latency)), policy


def _fresh_min_distance(p, t, q):
    """Smallest FCL distance over the recorded states, a freshly built Scene at each state's time."""
    return min(Scene(p.arm, p.obstacles_at(ti)).distance(qi) for ti, qi in zip(t, q))


@pytest.mark.parametrize("name", ["dynamic-1-011-sliding-wall", "dynamic-1-007-closing-walls"])
def test_fluid_keeps_clear_of_moving_walls_with_a_command_in_flight(name):
    # these committed scenes collided at t ~ 0.59 s with latency measured: the arm ran at full speed into the wall
    # model's front stagnation point and the step still in flight carried it in (docs/dynamic.md)
    p = load_problem(ROOT / "problems" / "dynamic" / f"{name}.toml")
    ep, policy = _fluid_episode(p, "measured")
    assert ep.outcome == Outcome.REACHED
    assert recheck_trajectory(p, ep.t, ep.q) is None
    # fresh FCL scenes at every tick see no contact (the models' 5 mm margin keeps ~5 mm on an idle machine; a
    # loaded one delays calls by more than the tick the prediction assumed, which eats into it)
    assert _fresh_min_distance(p, ep.t, ep.q) > 0.0
    assert all(deliver >= called + 1 for called, deliver in ep.calls)


def test_the_predicted_state_is_where_the_simulator_puts_the_arm():
    p = load_problem(ROOT / "problems" / "dynamic" / "dynamic-1-011-sliding-wall.toml")
    record = []
    ep, _ = _fluid_episode(dataclasses_replace_horizon(p, 1.0), "measured", record)
    dt = p.dynamics.period
    assert len(record) == len(ep.calls) > 50
    checked = 0
    for (t, predicted, delay), (called, deliver) in zip(record, ep.calls):
        assert round(t / dt) == called
        if deliver < len(ep.q) and deliver - called == delay:  # (a loaded machine can delay a call by more)
            assert np.allclose(predicted, ep.q[deliver], atol=1e-12)
            checked += 1
    assert checked >= len(record) // 2


def dataclasses_replace_horizon(p, horizon):
    import dataclasses

    return dataclasses.replace(p, dynamics=dataclasses.replace(p.dynamics, horizon=horizon))


def test_inflated_grows_each_obstacle_by_its_estimated_approach():
    from fluidbench.bench.dynamic import inflated
    from fluidbench.world.scene import Box, Wall

    # a wall closing in at 0.3 m/s (offset 1.5 -> 1.497 in 0.01 s): moved into the free side by 0.3 * window
    before, now = Wall((1.5, 0.0), (-2.0, 0.0)), Wall((1.497, 0.0), (-2.0, 0.0))
    (grown,), (amount,) = inflated((0.0, (before,)), 0.01, (now,), 0.02, 3.0)
    assert amount == pytest.approx(0.3 * 0.02) and grown.offset == pytest.approx(now.offset - 0.006)
    # receding or sliding along its own line: not grown
    assert inflated((0.0, (now,)), 0.01, (before,), 0.02, 3.0)[1] == (0.0,)
    assert inflated((0.0, (now,)), 0.01, (Wall((1.497, 0.7), (-1.0, 0.0)),), 0.02, 3.0)[1] == (0.0,)
    # a wall turning at 0.1 rad/s about its point (1, 0): points within reach 3 m move <= 0.1 * (1 + 3) m/s, plus
    # the closing of its offset (1 -> cos 0.001)
    turned = Wall((1.0, 0.0), (-math.cos(0.001), -math.sin(0.001)))
    _, (amount,) = inflated((0.0, (Wall((1.0, 0.0), (-1.0, 0.0)),)), 0.01, (turned,), 0.02, 3.0)
    assert amount == pytest.approx((0.1 * 4.0 + (1.0 - math.cos(0.001)) / 0.01) * 0.02, rel=1e-9)
    # a box moving at 0.5 m/s and turning at 0.2 rad/s: grown by (0.5 + 0.2 * half diagonal) * window per side
    b0, b1 = Box((2.0, 0.0), (0.3, 0.4)), Box((2.003, 0.004), (0.3, 0.4), yaw=0.002)
    (g,), (amount,) = inflated((0.0, (b0,)), 0.01, (b1,), 0.02, 3.0)
    assert amount == pytest.approx((0.5 + 0.2 * 0.25) * 0.02, rel=1e-6)
    assert g.size == pytest.approx((0.3 + 2 * amount, 0.4 + 2 * amount)) and g.center == b1.center
    assert inflated(None, 0.0, (b1,), 0.02, 3.0)[1] == (0.0,)  # no previous snapshot: speed taken as 0


# ------------------------------------------------------------------ OMPL policies: shortcut plans, grown walls
@pytest.fixture(scope="module")
def paper_rrt():
    from fluidbench.bench.harness import seed_ompl

    seed_ompl(1)
    p = private_problem(load_problem(ROOT / "problems" / "paper_walls.toml"))
    planner = resolve_presets(["rrtconnect_exact"])[0].build()
    planner.setup(p)
    return p, planner


def test_simplify_shortens_a_plan_on_the_planners_own_checker(paper_rrt):
    p, planner = paper_rrt
    query = p.query("paper")
    raw = np.asarray(planner.solve(query, 1.0, 3).path)
    short = planner.simplify(raw, 0.05)
    def length(x):
        return float(np.sum(np.linalg.norm(np.diff(x, axis=0), axis=1)))
    assert np.allclose(short[0], raw[0]) and np.allclose(short[-1], raw[-1])
    assert length(short) < length(raw) and planner.path_valid(short)
    assert planner.simplify(raw, 0.0) is not None and np.array_equal(planner.simplify(raw, 0.0), raw)


def test_every_tick_with_shortcuts_goes_straight_where_the_straight_line_is_free():
    # the paper's query with only the left wall (x = -1.7): the joint-space straight line (the arm sweeping through
    # theta = 0, pointing right) is free, so a shortcut plan is that line and every joint travels pi rad at the
    # speed limit; without shortcuts each tick follows a fresh random path and the arm wanders
    from fluidbench.bench.dynamic import OmplPolicy
    from fluidbench.bench.harness import seed_ompl

    half_pi = math.pi / 2
    p = private_problem(parse_problem({
        "name": "left", "arm": {"links": [1.0, 1.0, 1.0]},
        "obstacles": [{"type": "wall", "point": [-1.7, 0.0], "normal": [1.0, 0.0]}],
        "dynamics": {"horizon": 8.0},
        "queries": [{"name": "q", "start": [-half_pi] * 3, "goal": [half_pi] * 3}]}))
    seed_ompl(1)
    planner = resolve_presets(["rrtconnect_exact"])[0].build()
    planner.setup(p)
    query = p.queries[0]
    shortened = simulate(p, query, OmplPolicy(planner, p, query, "every-tick", 1), NONE)
    assert shortened.outcome == Outcome.REACHED and recheck_trajectory(p, shortened.t, shortened.q) is None
    assert shortened.time_to_goal_s <= math.pi / p.dynamics.max_joint_speed + 0.05
    raw = simulate(p, query, OmplPolicy(planner, p, query, "every-tick", 1, shortcut=False), NONE)
    assert raw.outcome == Outcome.TIMEOUT
    # the defaults (docs/dynamic.md): every-tick shortens its plans, on-invalid follows the raw solution
    assert OmplPolicy(planner, p, query, "every-tick", 1).shortcut
    assert not OmplPolicy(planner, p, query, "on-invalid", 1).shortcut


def test_ompl_policy_plans_against_walls_moved_by_margin_and_approach():
    from fluidbench.bench.dynamic import OMPL_MARGIN_M, OmplPolicy, snapshot

    class Recorder:
        """Stands in for an OmplPlanner: records the obstacles it is given, never plans."""

        def __init__(self):
            self.posed = []

        def set_obstacles(self, obstacles):
            self.posed.append(tuple(obstacles))

        def path_valid(self, path):
            return True

        def solve(self, query, budget_s, seed):
            from fluidbench.planning.contract import PlanResult, Status

            return PlanResult(Status.TIMEOUT)

    # a wall closing in at 0.25 m/s; latency measured: window = (delay 1 + 1) ticks of 0.01 s
    p = _problem({"type": "wall", "point": [2.0, 1.5], "normal": [0.0, -1.0],
                  "motion": {"type": "linear", "velocity": [0.0, -0.25]}}, horizon=1.0)
    recorder = Recorder()
    policy = OmplPolicy(recorder, p, p.queries[0], "every-tick", 1, delayed=True)
    q = np.zeros(3)
    for k in range(3):
        policy.act(k * 0.01, q, snapshot(p, k * 0.01, 1.0))
    offsets = [posed[0].offset for posed in recorder.posed]
    seen = [1.5 - 0.25 * 0.01 * k for k in range(3)]
    assert offsets[0] == pytest.approx(seen[0] - OMPL_MARGIN_M)  # no previous snapshot: speed 0
    for k in (1, 2):
        assert offsets[k] == pytest.approx(seen[k] - OMPL_MARGIN_M - 0.25 * 0.02, abs=1e-12)


def test_the_step_filter_caps_the_approach_to_every_model_and_stays_collision_free():
    # states within 0.05 rad of a model of the paper's walls, at random and on the start's way into the front
    # stagnation point of the joint-3 model centred at (0, 0, 0): the filtered step may shrink no model distance by
    # more than BARRIER_RATE, never exceeds the speed limit, and ends collision-free by FCL (the models' 5 mm
    # margin); the unfiltered field step breaks the cap on the way into the stagnation point
    from fluidbench.bench.dynamic import BARRIER_RATE

    p = private_problem(load_problem(ROOT / "problems" / "paper_walls.toml"))
    planner = resolve_presets(["fluid"])[0].build()
    planner.setup(p)
    query = p.query("paper")
    policy = FluidPolicy(planner, p, query)
    guarded = planner.distances(policy.goal)[0] >= 0.0
    rng = np.random.default_rng(7)
    lower, upper = np.asarray(p.bounds.lower), np.asarray(p.bounds.upper)
    near, raw_breaks = 0, 0
    inward = iter(np.linspace(0.9, 0.3, 4000))
    while near < 200:
        x = rng.uniform(lower, upper) if near < 150 else next(inward) * np.asarray(query.start) + rng.normal(0, 1e-3, 3)
        dists, grads = planner.distances(x)
        if not 0.0 < dists[guarded].min() < 0.05 or np.max(np.abs(policy.goal - x)) <= policy.max_step:
            continue
        near += 1
        step, _ = policy._step(x, (dists, grads), guarded)
        assert np.max(np.abs(step)) <= policy.max_step + 1e-15
        after = planner.distances(x + step)[0]
        assert np.all(after[guarded] >= (1.0 - BARRIER_RATE) * dists[guarded] - 1e-12)
        assert p.scene.is_valid(x + step)
        unit, _ = planner.direction(x, policy.goal, policy.origin)
        if np.any(unit):
            raw = planner.distances(x + unit * policy.max_step / np.max(np.abs(unit)))[0]
            raw_breaks += bool(np.any(raw[guarded] < (1.0 - BARRIER_RATE) * dists[guarded]))
    assert raw_breaks > 0
