"""Moving obstacles (fluidbench.world.motion), their TOML form, and Scene.set_obstacles against a freshly built Scene."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fluidbench.world.arm import PlanarArm
from fluidbench.world.motion import (
    BASE_CHECK_STEP_M,
    Dynamics,
    Linear,
    Moving,
    Oscillate,
    Waypoints,
    base_clearance,
    base_covered,
)
from fluidbench.world.problem import parse_problem
from fluidbench.world.scene import Box, Scene, Wall

HALF_PI = math.pi / 2


def test_linear_box_moves_and_turns_about_its_centre():
    m = Moving(Box((2.0, 1.0), (0.3, 0.2), 0.1), Linear((-0.2, 0.1), yaw_rate=0.5))
    b = m.at(3.0)
    assert b.center == pytest.approx((2.0 - 0.6, 1.0 + 0.3)) and b.yaw == pytest.approx(0.1 + 1.5)
    assert b.size == (0.3, 0.2)
    assert m.velocity(3.0) == pytest.approx((-0.2, 0.1, 0.5))


def test_wall_normal_turns_about_its_point():
    m = Moving(Wall((1.5, 0.0), (-1.0, 0.0)), Linear((0.0, 0.1), yaw_rate=HALF_PI))
    w = m.at(1.0)  # point (1.5, 0.1); normal (-1, 0) turned by +90 degrees: (0, -1)
    assert w.point == pytest.approx((1.5, 0.1))
    assert w.normal == pytest.approx((0.0, -1.0), abs=1e-12)


def test_oscillation_and_phase():
    m = Moving(Box((1.0, 2.0), (0.2, 0.2)), Oscillate((0.0, 2.0), amplitude=0.3, period=4.0, phase=0.5))
    for t in (0.0, 0.7, 3.1):
        assert m.at(t).center == pytest.approx((1.0, 2.0 + 0.3 * math.sin(2 * math.pi * t / 4.0 + 0.5)))
        assert m.velocity(t)[1] == pytest.approx(0.3 * 2 * math.pi / 4.0 * math.cos(2 * math.pi * t / 4.0 + 0.5))


def test_waypoints_piecewise_linear_and_held():
    m = Moving(Box((2.0, 1.0), (0.2, 0.2)), Waypoints((0.0, 2.0, 5.0), ((2.0, 1.0), (1.0, 1.0), (1.0, 2.5))))
    assert m.at(1.0).center == pytest.approx((1.5, 1.0))
    assert m.at(3.5).center == pytest.approx((1.0, 1.75))
    assert m.at(9.0).center == pytest.approx((1.0, 2.5))  # held after the last time
    assert m.velocity(1.0) == pytest.approx((-0.5, 0.0, 0.0))
    assert m.velocity(9.0) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("motion", [Linear((-0.2, 0.1), 0.3), Oscillate((1.0, 1.0), 0.4, 3.0, 0.2),
                                    Waypoints((0.0, 1.0, 4.0), ((2.0, 1.0), (1.0, 1.5), (0.5, 2.0)))])
def test_speed_scale_is_time_scaling(motion):
    """Scale s multiplies velocities, yaw rates and frequency, and compresses waypoint times: pose(t; s) = pose(s t)."""
    m = Moving(Box((2.0, 1.0), (0.2, 0.2)), motion)
    for t in (0.3, 1.7):
        fast, slow = m.at(t, scale=2.5), m.at(2.5 * t)
        assert fast.center == pytest.approx(slow.center) and fast.yaw == pytest.approx(slow.yaw)
        assert m.velocity(t, 2.5) == pytest.approx(tuple(2.5 * v for v in m.velocity(2.5 * t)))


def test_velocity_matches_finite_differences():
    for motion in (Linear((0.3, -0.1), 0.2), Oscillate((1.0, 0.5), 0.3, 2.0, 1.0)):
        m = Moving(Box((2.0, 1.0), (0.2, 0.2), 0.3), motion)
        t, h = 0.8, 1e-6
        a, b = m.at(t - h, 1.5), m.at(t + h, 1.5)
        fd = ((b.center[0] - a.center[0]) / 2 / h, (b.center[1] - a.center[1]) / 2 / h, (b.yaw - a.yaw) / 2 / h)
        assert m.velocity(t, 1.5) == pytest.approx(fd, rel=1e-5, abs=1e-6)


def test_point_speed_bound_holds_for_sampled_points():
    """Every box point and every wall point within the arm's reach moves no faster than max_point_speed."""
    reach, dt = 3.0, 0.01
    rng = np.random.default_rng(3)
    for ob in (Box((1.5, 1.0), (0.4, 0.6), 0.2), Wall((1.2, 0.4), (-1.0, -0.2))):
        m = Moving(ob, Linear((-0.3, 0.2), yaw_rate=0.7))
        bound = m.max_point_speed(0.0, dt, reach)
        a, b = m.at(0.0), m.at(dt)
        for _ in range(200):
            if isinstance(ob, Box):  # a point fixed in the box frame
                u = rng.uniform(-0.5, 0.5, 2) * ob.size
                pa = _box_point(a, u)
                pb = _box_point(b, u)
            else:  # a point on the line at signed offset u from the point, within reach of the base
                u = rng.uniform(-1.0, 1.0) * (reach + math.hypot(*ob.point))
                pa, pb = _line_point(a, u), _line_point(b, u)
                if math.hypot(*pa) > reach:
                    continue
            assert np.hypot(*(pb - pa)) <= bound * dt * (1 + 1e-9)


def _box_point(box: Box, u: np.ndarray) -> np.ndarray:
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    return np.array(box.center) + np.array([c * u[0] - s * u[1], s * u[0] + c * u[1]])


def _line_point(wall: Wall, u: float) -> np.ndarray:
    n = wall.unit_normal
    return np.array(wall.point) + u * np.array([-n[1], n[0]])


def test_base_covered_at_the_analytic_time():
    # a 0.3 m box whose centre moves from (2, 0) towards the base at 0.2 m/s: its face x = c - 0.15 reaches the
    # origin at t = (2 - 0.15) / 0.2 = 9.25 s; the check reports the first sample with clearance <= 0.25 mm
    m = Moving(Box((2.0, 0.0), (0.3, 0.3)), Linear((-0.2, 0.0)))
    when = base_covered(m, horizon=20.0)
    assert 9.25 - 0.5 * BASE_CHECK_STEP_M / 0.2 - 1e-3 <= when <= 9.25
    assert base_covered(m, horizon=9.0) is None
    assert base_covered(m, horizon=5.0, scale=2.0) is not None  # 2x faster: covered at 4.625 s
    wall = Moving(Wall((1.0, 0.0), (-1.0, 0.0)), Linear((0.0, 0.0), yaw_rate=0.0))
    assert base_covered(wall, 20.0) is None
    assert base_clearance(Box((0.0, 0.0), (0.2, 0.4))) == pytest.approx(-0.1)


def test_dynamics_defaults_and_validation():
    d = Dynamics()
    assert (d.period, d.max_joint_speed, d.horizon, d.goal_tolerance) == (0.01, 1.0, 20.0, 0.02)
    assert d.max_step == pytest.approx(0.01)
    with pytest.raises(ValueError, match="period"):
        Dynamics(period=-1.0)


def _dynamic_table() -> dict:
    return {
        "name": "dyn", "arm": {"links": [1.0, 1.0, 1.0]},
        "obstacles": [
            {"type": "box", "center": [2.0, 1.0], "size": [0.3, 0.3],
             "motion": {"type": "oscillate", "axis": [0.0, 1.0], "amplitude": 0.5, "period": 4.0,
                        "phase": HALF_PI}},
            {"type": "wall", "point": [-1.25, 0.0], "normal": [1.0, 0.0]},
        ],
        "dynamics": {"period": 0.02, "horizon": 5.0},
        "queries": [{"name": "q", "start": [-HALF_PI] * 3, "goal": [HALF_PI] * 3}],
    }


def test_problem_with_motion_is_dynamic_and_uses_t0_poses():
    p = parse_problem(_dynamic_table())
    assert p.is_dynamic and p.dynamics == Dynamics(period=0.02, horizon=5.0)
    assert p.obstacles[0].center == pytest.approx((2.0, 1.5))  # phase pi/2: at t = 0 the box is +A along the axis
    assert p.scene.obstacles == p.obstacles
    assert p.obstacles_at(1.0)[0].center == pytest.approx((2.0, 1.0))
    assert p.obstacles_at(1.0)[1] == p.obstacles[1]
    static = parse_problem({**_dynamic_table(), "obstacles": [_dynamic_table()["obstacles"][1]]})
    assert not static.is_dynamic and static.obstacles_at(3.0) == static.obstacles


def test_set_obstacles_agrees_with_a_fresh_scene():
    arm = PlanarArm((1.0, 1.0, 1.0))
    first = (Wall((1.25, 0.0), (-1.0, 0.0)), Box((1.0, 1.5), (0.4, 0.3), 0.2), Wall((-1.4, 0.2), (1.0, 0.1)))
    moved = (Wall((0.8, 0.3), (-1.0, -0.4)), Box((0.2, 1.6), (0.4, 0.3), 1.1), Wall((-2.6, 0.0), (1.0, -0.3)))
    scene = Scene(arm, first)
    scene.set_obstacles(moved)
    fresh = Scene(arm, moved)
    rng = np.random.default_rng(5)
    states = rng.uniform(-math.pi, math.pi, (3000, 3))
    assert [scene.is_valid(q) for q in states] == [fresh.is_valid(q) for q in states]
    for q in states[:30]:
        assert scene.distance(q) == pytest.approx(fresh.distance(q), abs=1e-9)
    with pytest.raises(ValueError, match="keeps its size"):
        scene.set_obstacles((moved[0], Box((0.2, 1.6), (0.5, 0.3)), moved[2]))
    with pytest.raises(ValueError, match="is a Wall, not a Box"):
        scene.set_obstacles((moved[1], moved[1], moved[2]))
