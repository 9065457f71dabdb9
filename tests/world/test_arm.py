"""PlanarArm forward kinematics against hand values and a per-link loop."""

import math

import numpy as np
import pytest

from fluidbench.world.arm import PlanarArm

ARM = PlanarArm((1.0, 1.0, 1.0))


def test_straight_arm_along_x():
    p = ARM.joint_positions(np.zeros(3))
    np.testing.assert_allclose(p, [[0, 0], [1, 0], [2, 0], [3, 0]], atol=1e-15)
    np.testing.assert_allclose(ARM.end_effector([0.0, 0.0, 0.0]), [3.0, 0.0], atol=1e-15)


def test_up_right_down():
    p = ARM.joint_positions([math.pi / 2, 0.0, -math.pi / 2])
    np.testing.assert_allclose(p, [[0, 0], [0, 1], [1, 1], [1, 0]], atol=1e-15)


def test_absolute_angles_not_relative():
    # all links at pi/2 point straight up (absolute angles): tip (0, 3), not a curled arm
    np.testing.assert_allclose(ARM.end_effector(np.full(3, math.pi / 2)), [0.0, 3.0], atol=1e-15)


def test_random_configurations_against_loop():
    rng = np.random.default_rng(11)
    arm = PlanarArm((0.7, 1.3, 0.4, 0.9), width=0.05)
    Q = rng.uniform(-math.pi, math.pi, (200, arm.dof))
    P = arm.joint_positions(Q)
    for q, p in zip(Q, P):
        x = y = 0.0
        expected = [(0.0, 0.0)]
        for l, th in zip(arm.links, q):
            x += l * math.cos(th)
            y += l * math.sin(th)
            expected.append((x, y))
        np.testing.assert_allclose(p, expected, atol=1e-12)
    np.testing.assert_allclose(arm.end_effector(Q), P[:, -1], atol=0)


def test_shapes_and_segments():
    rng = np.random.default_rng(12)
    Q = rng.uniform(-3, 3, (4, 5, 3))
    assert ARM.joint_positions(Q).shape == (4, 5, 4, 2)
    seg = ARM.segments(Q)
    assert seg.shape == (4, 5, 3, 2, 2)
    assert ARM.segments(np.zeros(3)).shape == (3, 2, 2)
    assert ARM.end_effector(Q).shape == (4, 5, 2)
    p = ARM.joint_positions(Q)
    np.testing.assert_array_equal(seg[..., 0, :], p[..., :-1, :])  # start of link i = joint i
    np.testing.assert_array_equal(seg[..., 1, :], p[..., 1:, :])  # end of link i = joint i + 1
    lengths = np.linalg.norm(seg[..., 1, :] - seg[..., 0, :], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(ARM.links, lengths.shape), rtol=1e-12)


def test_properties_and_validation():
    assert ARM.dof == 3 and ARM.reach == 3.0 and ARM.width == 0.04
    with pytest.raises(ValueError):
        PlanarArm((1.0,))
    with pytest.raises(ValueError):
        PlanarArm((1.0, -1.0))
    with pytest.raises(ValueError):
        PlanarArm((1.0, float("nan")))
    with pytest.raises(ValueError):
        PlanarArm((1.0, 1.0), width=0.0)
