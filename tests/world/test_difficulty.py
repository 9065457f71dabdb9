"""fluidbench.world.difficulty: the tier rule (docs/problems.md "Witnesses and tiers"), the straight segment and the
detour ratio, wrap-aware."""

import math

import numpy as np
import pytest

from fluidbench.world.arm import PlanarArm
from fluidbench.world.difficulty import (
    EASY_MAX_DETOUR,
    MEDIUM_MAX_DETOUR,
    TIERS,
    Tier,
    detour_ratio,
    query_tier,
    straight_end,
    straight_valid,
    tier_of,
)
from fluidbench.world.scene import Scene, Wall

ARM = PlanarArm((1.0, 1.0, 1.0), 0.04)
WALLS = Scene(ARM, (Wall((1.25, 0.0), (-1.0, 0.0)), Wall((-1.25, 0.0), (1.0, 0.0))))
NO_WRAP = (False, False, False)
DOWN, UP = np.full(3, -math.pi / 2), np.full(3, math.pi / 2)


def test_tiers_easiest_first():
    assert TIERS == ("trivial", "easy", "medium", "hard") and [Tier(t) for t in TIERS] == list(Tier)
    assert 1.0 < EASY_MAX_DETOUR < MEDIUM_MAX_DETOUR


@pytest.mark.parametrize("detour, tier", [
    (1.0, "easy"), (EASY_MAX_DETOUR, "easy"), (np.nextafter(EASY_MAX_DETOUR, 2.0), "medium"),
    (MEDIUM_MAX_DETOUR, "medium"), (np.nextafter(MEDIUM_MAX_DETOUR, 2.0), "hard"), (3.0, "hard"),
])
def test_thresholds_map_as_documented(detour, tier):
    assert tier_of(False, detour) == tier


@pytest.mark.parametrize("detour", [1.0, 1.5, 10.0])
def test_a_straight_line_feasible_query_is_trivial_whatever_its_witness(detour):
    assert tier_of(True, detour) == Tier.TRIVIAL


def test_query_tier_checks_the_straight_segment_at_the_given_resolution():
    small = np.full(3, -1.5), np.array([-1.2, -1.5, -1.7])  # a straight segment clear of both walls
    detour_path = np.array([small[0], [-1.2, -1.2, -1.2], small[1]])
    assert straight_valid(WALLS, *small, NO_WRAP, 0.001)
    assert query_tier(WALLS, *small, detour_path, NO_WRAP, 0.001) == Tier.TRIVIAL
    # the paper query: the straight segment sweeps the arm through the walls; a long detour is hard
    assert not straight_valid(WALLS, DOWN, UP, NO_WRAP, 0.001)
    around = np.array([DOWN, [-1.5708, 3.0, 0.0], UP])
    assert detour_ratio(around, DOWN, UP, NO_WRAP) > MEDIUM_MAX_DETOUR
    assert query_tier(WALLS, DOWN, UP, around, NO_WRAP, 0.001) == Tier.HARD


def test_straight_distance_and_end_take_the_short_way_on_wrapped_joints():
    start, goal = np.array([3.0, 0.0, 0.0]), np.array([-3.0, 0.5, 0.0])
    wrap = (True, False, False)
    np.testing.assert_allclose(straight_end(start, goal, wrap), [2 * math.pi - 3.0, 0.5, 0.0])
    np.testing.assert_array_equal(straight_end(start, goal, NO_WRAP), goal)
    short = np.array([start, straight_end(start, goal, wrap)])
    assert detour_ratio(short, start, goal, wrap) == pytest.approx(1.0)
    assert detour_ratio(np.array([start, goal]), start, goal, wrap) == pytest.approx(math.hypot(6.0, 0.5) / math.hypot(
        2 * math.pi - 6.0, 0.5))


def test_detour_of_a_query_without_motion_is_one():
    assert detour_ratio(np.array([DOWN, DOWN]), DOWN, DOWN, NO_WRAP) == 1.0
