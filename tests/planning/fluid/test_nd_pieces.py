"""Bounded obstacles for n-link arms (fluid.nd_pieces, nd_field's pieces): the pieces' clearance against the planar
geometry (fluidbench.world.geometry) on seeded configurations of a 6-link arm with its gradient against central
differences, the radius as the ray's first exit, and the planner among boxes, disks and polygons at n = 4 and 6
with every path re-checked by FCL."""

from __future__ import annotations

import numpy as np
import pytest

from fluidbench.planning.fluid import nd_field
from fluidbench.planning.fluid.nd_maps import aux_size
from fluidbench.planning.fluid.nd_pieces import piece_gap, piece_rho
from fluidbench.planning.fluid.raycast import RayOptions, _table_block, convex_parts
from fluidbench.world.arm import PlanarArm
from fluidbench.world.exact_checker import pack_world, path_checks, state_free
from fluidbench.world.geometry import convex_clearance, disk_clearance
from fluidbench.world.scene import Box, Disk, Polygon, Scene

ARM = PlanarArm((0.6, 0.5, 0.5, 0.45, 0.5, 0.45), 0.04)
SHAPES = (Disk((0.9, 1.4), 0.3), Polygon(((1.0, -0.8), (2.0, -0.8), (2.0, 0.2), (1.6, 0.2), (1.6, -0.4), (1.0, -0.4))),
          Box((-1.4, 0.6), (0.5, 0.3), 0.4))
MARGIN = 0.005


def _truth(part, Q: np.ndarray) -> np.ndarray:
    if isinstance(part, Disk):
        return disk_clearance(ARM, part.center, part.radius, Q)
    ring = part
    if isinstance(part, Box):  # the box's corners, turned and moved, counter-clockwise
        c, s = np.cos(part.yaw), np.sin(part.yaw)
        half = 0.5 * np.asarray(part.size)
        ring = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half @ np.array([[c, s], [-s, c]]) + part.center
    return convex_clearance(ARM, ring, Q)


@pytest.mark.parametrize("lo, hi", [(2, 4), (2, 6), (5, 5)])
def test_piece_gap_is_the_least_link_clearance_and_its_gradient(lo, hi):
    """piece_gap over links lo..hi equals the planar geometry's least clearance of those links minus the margin (to
    1e-9 m where no bounding-circle bound stands in), and its gradient matches central differences, on 6 links."""
    rng = np.random.default_rng(7)
    draws = rng.uniform(-np.pi, np.pi, size=(6000, 6))
    grad, other = np.zeros(6), np.zeros(6)
    for shape in SHAPES:
        for _, part in convex_parts(shape):
            block = _table_block(ARM, part, lo, hi, MARGIN, RayOptions())
            truth = _truth(part, draws)[:, lo - 1:hi].min(axis=1) - MARGIN
            chosen = np.concatenate([np.flatnonzero(truth < 0)[:40], np.flatnonzero(np.abs(truth) < 0.1)[:80]])
            assert len(chosen) > 60
            for q, expected in zip(draws[chosen], truth[chosen]):
                assert piece_gap(q, np.asarray(ARM.links), block, 0, grad) == pytest.approx(expected, abs=1e-9)
                if expected > 1e-3:
                    fd = np.array([(piece_gap(q + 1e-7 * e, np.asarray(ARM.links), block, 0, other)
                                    - piece_gap(q - 1e-7 * e, np.asarray(ARM.links), block, 0, other)) / 2e-7
                                   for e in np.eye(6)])
                    np.testing.assert_allclose(grad, fd, atol=1e-5)


def test_piece_rho_is_the_first_exit_warm_or_cold():
    """From a centre inside link 5's set of the disk, rho(u) is where links 2-5's gap crosses 0 along the ray (every
    scan sample before it inside), the cap where the ray never leaves; a warm start from either side agrees."""
    links = np.asarray(ARM.links)
    block = _table_block(ARM, SHAPES[0], 2, 5, MARGIN, RayOptions())
    rng = np.random.default_rng(3)
    grad, work = np.zeros(5), np.zeros(6)
    centres = [q[:5] for q in rng.uniform(-np.pi, np.pi, size=(20000, 6))
               if piece_gap(q, links, block, 0, work) < -0.02][:10]
    assert len(centres) == 10
    tested = 0
    for c in centres:
        for _ in range(8):
            u = rng.normal(size=5)
            u /= np.linalg.norm(u)
            rho = piece_rho(c, u, 5, links, block, 0, 0.0, grad)
            if rho >= block[1, 3]:
                continue
            q = np.zeros(6)
            q[:5] = c + rho * u
            assert piece_gap(q, links, block, 0, work) == pytest.approx(0.0, abs=1e-9)
            for t in np.arange(block[3, 2], rho - 1e-9, block[3, 2]):
                q[:5] = c + t * u
                assert piece_gap(q, links, block, 0, work) < 0.0
            q[:5] = c + (rho + 0.02) * u
            if piece_gap(q, links, block, 0, work) > 0.0:  # a clean exit: warm starts find it too
                for guess in (0.7 * rho, rho + 0.02):
                    assert piece_rho(c, u, 5, links, block, 0, guess, grad) == pytest.approx(rho, abs=1e-9)
            tested += 1
    assert tested > 30


def _pieces_scene(n: int):
    """Two walls, a disk, a box and a non-convex polygon that links 2..n reach (n equal links, reach 3 m), bounds
    [-pi, pi]^n."""
    arm, walls = nd_field.two_walls(n)
    obstacles = [*walls, Disk((0.3, 2.0), 0.25), Box((-0.8, -1.9), (0.4, 0.3), 0.3),
                 Polygon(((0.5, -2.0), (1.0, -2.2), (1.2, -1.7), (0.9, -1.9)))]
    return arm, obstacles, np.full(n, -np.pi), np.full(n, np.pi)


@pytest.mark.parametrize("n", [4, 6])
def test_the_planner_solves_queries_among_boxes_disks_and_polygons_with_fcl_valid_paths(n):
    """Two walls and a disk, an L polygon and a box the arm can reach with links 2..n (reach 3 m): of 12 seeded
    random queries whose straight segment the exact checker rejects, >= 10 are solved, each path FCL-valid; some
    solve added pieces."""
    arm, obstacles, lower, upper = _pieces_scene(n)
    world, scene = pack_world(arm, obstacles), Scene(arm, obstacles)
    models = nd_field.build_models(arm.links, arm.width, obstacles, lower, upper)
    assert len(models.parts) == 2 + len(obstacles[4].rings)
    rng = np.random.default_rng([11, n])
    solved = pieces = done = 0
    while done < 12:
        a, b = rng.uniform(lower, upper), rng.uniform(lower, upper)
        if not (state_free(a, world) and state_free(b, world)) or path_checks(np.stack([a, b]), 0.01, world)[0] < 0:
            continue
        try:
            result = nd_field.plan_among(models, world, lower, upper, a, b)
        except ValueError as error:
            assert "lies inside" in str(error)
            continue
        done += 1
        if result.solved:
            assert scene.path_valid(result.path)
            np.testing.assert_allclose(result.path[[0, -1]], np.stack([a, b]))
            solved += 1
            pieces += result.pieces > 0
    assert solved >= 10 and pieces >= 1


def test_a_six_link_query_once_lost_at_a_joint_limit_is_solved_and_passes_the_strict_recheck():
    """The 11th seeded blocked query of the scene above at n = 6 (rng [11, 6]): before the guard held the joint-limit
    axes, the prefix was kept past a new piece and the subgoals were spread, it ended in a motion the exact checker
    rejects; now it is solved and FCL accepts it at the harness's strict resolution (1e-3 rad)."""
    arm, obstacles, lower, upper = _pieces_scene(6)
    world, scene = pack_world(arm, obstacles), Scene(arm, obstacles)
    models = nd_field.build_models(arm.links, arm.width, obstacles, lower, upper)
    rng = np.random.default_rng([11, 6])
    done = 0
    while True:
        a, b = rng.uniform(lower, upper), rng.uniform(lower, upper)
        if not (state_free(a, world) and state_free(b, world)) or path_checks(np.stack([a, b]), 0.01, world)[0] < 0:
            continue
        if done == 10:
            break
        try:
            nd_field.plan_among(models, world, lower, upper, a, b)
        except ValueError:
            continue
        done += 1
    result = nd_field.plan_among(models, world, lower, upper, a, b)
    assert result.solved, result.message
    assert scene.path_valid(result.path, 0.001)
    np.testing.assert_allclose(result.path[[0, -1]], np.stack([a, b]))


def _models_with_a_piece(n: int = 4):
    """The scene above with one piece: the one covering the first contact on a seeded blocked segment."""
    arm, obstacles, lower, upper = _pieces_scene(n)
    world = pack_world(arm, obstacles)
    models = nd_field.build_models(arm.links, arm.width, obstacles, lower, upper)
    rng = np.random.default_rng([12, n])
    while True:
        a, b = rng.uniform(lower, upper), rng.uniform(lower, upper)
        if not (state_free(a, world) and state_free(b, world)):
            continue
        hit, _ = nd_field._first_collision(a, b, 0.01, world)
        piece = None if hit is None else nd_field._new_piece(models, hit, (a, b))
        if piece is not None:
            return models.with_piece(*piece), world, lower, upper, a, b, hit


def _outside(models, q: np.ndarray) -> bool:
    aux, s = np.zeros(aux_size(len(q))), np.zeros(len(q))
    return all(nd_field.model_state(int(models.kinds[i]), models.rows[i], int(models.dims[i]), len(q), q, s, aux,
                                    models.table) >= 0.0 for i in range(len(models.names)))


def test_a_prefix_ending_inside_a_new_piece_is_cut_back_to_its_last_state_outside_every_model():
    """The rows of a->hit (rad) with the piece covering hit: _last_outside gives a row outside every model, every
    later row lies inside one (so the resumed integration keeps the most of the certified prefix), and a prefix of
    the start alone gives 0."""
    models, _, _, _, a, _, hit = _models_with_a_piece()
    kept = a + np.linspace(0.0, 1.0, 200)[:, None] * (hit - a)
    assert not _outside(models, kept[-1])
    j = nd_field._last_outside(models, kept)
    assert 0 < j < len(kept) - 1
    assert _outside(models, kept[j])
    assert not any(_outside(models, row) for row in kept[j + 1:])
    assert nd_field._last_outside(models, kept[:1]) == 0


def test_a_subgoal_is_the_valid_draw_farthest_from_the_earlier_stops(monkeypatch):
    """The subgoal is in the 1.5 rad ball, in the bounds, collision-free and outside every model; with the same
    draws it is at least as far from its nearest stop as the first valid draw alone (SUBGOAL_PICKS = 1), and
    strictly farther on some seeds."""
    models, world, lower, upper, a, _, _ = _models_with_a_piece()
    stops = np.stack([a, a + 0.5])
    farther = 0
    for seed in range(8):
        picked, _ = nd_field._subgoal(models, world, a, lower, upper, np.random.default_rng(seed), stops)
        assert picked is not None and np.linalg.norm(picked - a) <= nd_field.SUBGOAL_RAD
        assert np.all(picked >= lower) and np.all(picked <= upper)
        assert state_free(picked, world) and _outside(models, picked)
        with monkeypatch.context() as patch:
            patch.setattr(nd_field, "SUBGOAL_PICKS", 1)
            first, _ = nd_field._subgoal(models, world, a, lower, upper, np.random.default_rng(seed), stops)
        gap = [np.min(np.linalg.norm(stops - x, axis=1)) for x in (picked, first)]
        assert gap[0] >= gap[1]
        farther += gap[0] > gap[1]
    assert farther >= 1
