"""Every Robot quantity equals what `telesync model` prints, to 1e-12."""

import numpy as np
import pytest

import telesync
from conftest import MODELS

CASES = [
    # (URDF, tool, gravity): the paper's slave in its vertical plane, and a spatial arm.
    ("slave_planar3.urdf", "tool", (0.0, -9.81, 0.0)),
    ("arm7.urdf", "panda_link8", (0.0, 0.0, -9.81)),
]


def numbers(x):
    return ",".join(repr(float(v)) for v in x)


@pytest.mark.parametrize("urdf, tool, gravity", CASES)
def test_every_quantity_matches_the_model_command(telesync_model, urdf, tool, gravity):
    robot = telesync.Robot.from_urdf(MODELS / urdf, tool, gravity=gravity)
    rng = np.random.default_rng(12)
    for _ in range(2):
        q = rng.uniform(-1.5, 1.5, robot.dof)
        v = rng.uniform(-2.0, 2.0, robot.dof)
        tau = rng.uniform(-3.0, 3.0, robot.dof)
        expected = telesync_model(
            str(MODELS / urdf),
            "--tool",
            tool,
            "--q",
            numbers(q),
            "--v",
            numbers(v),
            "--tau",
            numbers(tau),
            "--gravity",
            numbers(gravity),
        )
        assert robot.joint_names == expected["joints"]
        got = {
            "tool_position": robot.tool_position(q),
            "link_end_positions": robot.link_end_positions(q),
            "jacobian": robot.jacobian(q),
            "mass_matrix": robot.mass_matrix(q),
            "gravity_torque": robot.gravity_torque(q),
            "bias": robot.bias(q, v),
            "acceleration": robot.forward_dynamics(q, v, tau),
            "kinetic_energy": robot.kinetic_energy(q, v),
            "potential_energy": robot.potential_energy(q),
        }
        for name, value in got.items():
            want = np.asarray(expected[name], dtype=float)
            assert np.shape(value) == want.shape, name
            np.testing.assert_allclose(value, want, rtol=0, atol=1e-12, err_msg=name)


def test_builtin_robots_are_the_shipped_files():
    slave = telesync.Robot.builtin("slave_planar3")
    from_file = telesync.Robot.from_urdf(
        MODELS / "slave_planar3.urdf", "tool", base="base", gravity=(0.0, -9.81, 0.0)
    )
    q = [0.4, -0.3, 0.8]
    np.testing.assert_array_equal(slave.mass_matrix(q), from_file.mass_matrix(q))
    np.testing.assert_array_equal(slave.gravity_torque(q), from_file.gravity_torque(q))
    assert slave.dof == 3 and slave.joint_names == ["joint1", "joint2", "joint3"]
    np.testing.assert_array_equal(slave.upper, [2.618] * 3)
    np.testing.assert_array_equal(slave.lower, [-2.618] * 3)
    np.testing.assert_array_equal(slave.effort, [10.0] * 3)
    arm = telesync.Robot.builtin("arm7")
    assert arm.dof == 7
    np.testing.assert_array_equal(arm.gravity, [0.0, 0.0, -9.81])
