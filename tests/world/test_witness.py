"""fluidbench.world.witness: the screened strict check gives FCL's verdict (Scene.first_invalid), a clip between
coarse states is found at the strict resolution, and the endpoint and bounds rules of a witness."""

import math

import numpy as np
import pytest

from fluidbench.world.arm import PlanarArm
from fluidbench.world.geometry import clearance
from fluidbench.world.scene import Box, Scene, Wall
from fluidbench.world.witness import ENDPOINT_TOL_RAD, clearance_bound, first_collision, segment_states, witness_error

ARM = PlanarArm((1.0, 1.0, 1.0), 0.04)
SCENE = Scene(ARM, (Wall((1.25, 0.0), (-1.0, 0.0)), Box((-1.2, 1.6), (0.4, 0.6), 0.2)))
LOWER, UPPER = np.full(3, -math.pi), np.full(3, math.pi)
NO_WRAP = (False, False, False)


def test_the_screened_check_gives_fcls_verdict_on_random_paths():
    rng = np.random.default_rng(11)
    verdicts = []
    for _ in range(80):
        path = rng.uniform(-math.pi, math.pi, size=(int(rng.integers(2, 5)), 3))
        path[1:] = path[0] + 0.4 * (path[1:] - path[0])  # shorter paths: some are free, some are not
        expected = SCENE.first_invalid(path, 0.005)
        assert first_collision(SCENE, path, 0.005) == expected
        verdicts.append(expected)
    assert None in verdicts and any(v is not None and v > 0 for v in verdicts)  # free paths and later segments


def test_the_clearance_bound_never_exceeds_the_exact_clearance():
    """On states of an unequal arm around a wall and rotated boxes (a long thin one too): the bound is <= the exact
    planar clearance wherever that is positive, and <= 0 wherever the arm touches an obstacle."""
    arm = PlanarArm((1.1, 0.7, 0.9), 0.05)
    obstacles = (Wall((0.0, -1.3), (0.2, 1.0)), Box((1.4, 1.1), (0.5, 0.2), 0.7), Box((-1.0, 1.6), (3.5, 0.1), -0.2))
    states = np.random.default_rng(5).uniform(-math.pi, math.pi, size=(20000, 3))
    exact, bound = clearance(arm, obstacles, states), clearance_bound(arm, obstacles, states)
    free = exact > 0
    assert np.all(bound[free] <= exact[free] + 1e-12) and np.all(bound[~free] <= 0.0)
    assert free.mean() > 0.3 and np.median(exact[free] - bound[free]) < 0.01  # both kinds of state, a tight bound


def test_the_screen_counts_no_checks():
    before = SCENE.checks
    first_collision(SCENE, np.array([[-1.5, -1.5, -1.5], [1.5, 1.5, 1.5]]), 0.01)
    assert SCENE.checks == before


def test_a_clip_between_coarse_states_is_found_at_the_strict_resolution():
    """A 5 mm box 2.9 m out, halfway between the arm's two straight poses 0.05 rad apart: every coarse state is
    free, the strict states are not."""
    box = Box((2.9 * math.cos(0.025), 2.9 * math.sin(0.025)), (0.005, 0.005), 0.025)
    scene = Scene(ARM, (box,))
    path = np.array([[0.0] * 3, [0.05] * 3])
    assert first_collision(scene, path, 0.05) is None and scene.path_valid(path, 0.05)
    assert first_collision(scene, path, 0.005) == 0 == scene.first_invalid(path, 0.005)


def test_segment_states_are_first_invalids_states():
    path = np.array([[0.0, 0.0, 0.0], [0.1, -0.03, 0.0], [0.1, -0.03, 0.0], [0.0, 0.2, 0.05]])
    states, segment = segment_states(path, 0.01)
    manual = [path[0]] + [s for i in range(3) for s in Scene._segment(path[i], path[i + 1], 0.01, False)]
    np.testing.assert_array_equal(states, np.array(manual))
    assert segment.tolist() == [0] + [0] * 10 + [2] * 23


@pytest.mark.parametrize("path, where, reason", [
    ([[-1.5, -1.5, -1.5], [-1.2, -1.5, -1.7]], None, None),
    ([[-1.5, -1.5, -1.5 + 2 * ENDPOINT_TOL_RAD], [-1.2, -1.5, -1.7]], "", "does not start at the start"),
    ([[-1.5, -1.5, -1.5], [-1.2, -1.5, -1.7 + 2 * ENDPOINT_TOL_RAD]], "", "does not end at the goal"),
    ([[-1.5, -1.5, -1.5], [-1.5, -3.2, -1.5], [-1.2, -1.5, -1.7]], "[1][1]", "outside the bounds"),
    ([[-1.5, -1.5, -1.5], [0.0, 0.0, 0.0], [-1.2, -1.5, -1.7]], "", "collides with an obstacle on segment 0"),
])
def test_witness_rules(path, where, reason):
    error = witness_error(np.array(path), np.full(3, -1.5), np.array([-1.2, -1.5, -1.7]), LOWER, UPPER, NO_WRAP,
                          SCENE, 0.001)
    if reason is None:
        assert error is None
    else:
        assert error[0] == where and reason in error[1], error


def test_a_witness_may_end_at_the_goal_modulo_2_pi_on_a_wrapped_joint():
    free = Scene(ARM, ())
    start, goal = np.array([3.0, 0.0, 0.0]), np.array([-3.0, 0.0, 0.0])
    across = np.array([start, [3.0 + (2 * math.pi - 6.0), 0.0, 0.0]])  # the short way, through pi
    wrap = (True, False, False)
    assert witness_error(across, start, goal, LOWER, UPPER, wrap, free, 0.001) is None
    wide = UPPER + 1.0  # a joint that does not wrap: the path ends 2 pi - 6 rad past the goal's angle
    assert "does not end at the goal" in witness_error(across, start, goal, LOWER, wide, NO_WRAP, free, 0.001)[1]
