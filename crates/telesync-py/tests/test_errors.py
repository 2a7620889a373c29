"""Bad input raises ValueError with the Rust message (file and line for files); a rejected step
raises telesync.StepError and leaves the controller's state unchanged."""

import math

import numpy as np
import pytest

import telesync


def test_step_error_is_a_value_error():
    assert issubclass(telesync.StepError, ValueError)


def test_malformed_urdf_names_the_file_and_line(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text('<?xml version="1.0"?>\n<robot name="x">\n  <link name="a">\n</robot>\n')
    with pytest.raises(ValueError, match=r"broken\.urdf:\d+"):
        telesync.Robot.from_urdf(path, "a")


def test_missing_tool_link_is_named(tmp_path):
    with pytest.raises(ValueError, match="no link named `nowhere`"):
        telesync.Robot.from_urdf(
            telesync_models() / "slave_planar3.urdf", "nowhere"
        )


def telesync_models():
    from conftest import MODELS

    return MODELS


def test_scenario_error_names_the_file_and_line(tmp_path):
    text = telesync.default_scenario().replace("kp = [1000.0, 1000.0]", "kp = [-1.0, 1000.0]")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    line = next(i for i, l in enumerate(text.splitlines(), 1) if l.startswith("kp ="))
    with pytest.raises(ValueError, match=rf"bad\.toml:{line}: controller\.kp: .*gains must be ≥ 0"):
        telesync.Scenario(path)
    with pytest.raises(ValueError, match=rf"bad\.toml:{line}"):
        telesync.ControllerParams.from_scenario(str(path))
    with pytest.raises(ValueError, match=r"unknown field"):
        telesync.Scenario(text.replace("[plant]", "[plant]\ncolour = 1"))


def test_bad_parameters_raise_value_error_and_unknown_names_type_error():
    with pytest.raises(ValueError, match="rho"):
        telesync.ControllerParams.paper(3, rho=0.0)
    with pytest.raises(ValueError, match="gamma"):
        telesync.ControllerParams.paper(3, gamma=[0.1, 0.1])
    with pytest.raises(ValueError, match="obstacle_distance"):
        telesync.ControllerParams.paper(3, obstacle_distance="nearest")
    with pytest.raises(TypeError, match='no field "kq"'):
        telesync.ControllerParams.paper(3, kq=1.0)
    with pytest.raises(ValueError, match="the robot needs 3"):
        telesync.Controller(telesync.Robot.builtin("slave_planar3"), telesync.ControllerParams.paper(7))


def test_robot_rejects_bad_vectors():
    robot = telesync.Robot.builtin("slave_planar3")
    with pytest.raises(ValueError, match="q has 2 entries, the model needs 3"):
        robot.mass_matrix([0.0, 0.0])
    with pytest.raises(ValueError, match=r"v\[1\] is not finite"):
        robot.bias([0.0, 0.0, 0.0], [0.0, math.nan, 0.0])
    with pytest.raises(ValueError, match="at most 4096"):
        robot.mass_matrix(np.zeros(10_000))
    with pytest.raises(ValueError, match="no built-in robot"):
        telesync.Robot.builtin("arm8")


def controller_pair():
    """Two controllers on the same readings: one sees a rejected reading in between."""
    robot = telesync.Robot.builtin("slave_planar3")
    make = lambda: telesync.Controller(robot, telesync.ControllerParams.paper(3), master=telesync.PaperMaster())
    return make(), make()


STATE = ("q_i", "tau_o", "S", "ticks", "master_time", "master_velocity")


def equal_states(a, b):
    return all(np.array_equal(a[k], b[k]) for k in STATE)


READINGS = dict(obstacles=[(0.03, -0.28)], obstacle_radius=0.02)


@pytest.mark.parametrize(
    "bad",
    [
        dict(q=[0.0, math.nan, 0.0]),
        dict(v=[math.inf, 0.0, 0.0]),
        dict(q=[0.0, 0.0]),
        dict(master_q=[0.0, math.nan, 0.0]),
        dict(t=0.004),  # not after the previous tick
    ],
)
def test_rejected_step_leaves_the_state_unchanged(bad):
    tested, twin = controller_pair()
    q, v, mq = np.array([0.1, 0.2, -0.1]), np.zeros(3), np.array([0.0, 1.5, 0.1])
    for k in range(3):
        for c in (tested, twin):
            c.step(0.002 * k, q, v, master_q=mq + 0.01 * k, **READINGS)
    before = tested.state
    assert before["master_time"] == 0.004 and np.any(before["master_velocity"] != 0.0)
    args = dict(t=0.008, q=q, v=v, master_q=mq + 0.2)
    args.update(bad)
    tau_out = np.full(3, 7.0)
    with pytest.raises(telesync.StepError):
        tested.step(args.pop("t"), args.pop("q"), args.pop("v"), **args, **READINGS, tau_out=tau_out)
    # The controller, the master's velocity estimate (its last reading included) and tau_out
    # are as they were, though the master's reading was good and read before the rejection.
    assert equal_states(tested.state, before)
    np.testing.assert_array_equal(tau_out, 7.0)
    # The next good step gives the same torque as the twin that never saw the bad reading:
    # q_I, τ_O, S and the master's velocity estimate were all left as they were.
    a = tested.step(0.008, q, v, master_q=mq + 0.05, **READINGS)
    b = twin.step(0.008, q, v, master_q=mq + 0.05, **READINGS)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert equal_states(tested.state, twin.state)
    assert np.any(a.target_velocity != 0.0)  # the estimator is part of what is compared


def test_step_needs_the_target_its_controller_reads():
    robot = telesync.Robot.builtin("slave_planar3")
    direct = telesync.Controller(robot)
    with pytest.raises(ValueError, match="no master"):
        direct.step(0.0, [0, 0, 0], [0, 0, 0])
    with pytest.raises(telesync.StepError, match="target position: expected 2 entries, got 3"):
        direct.step(0.0, [0, 0, 0], [0, 0, 0], target=[0.2, -0.3, 0.0])
    with pytest.raises(ValueError, match="master_q"):
        direct.step(0.0, [0, 0, 0], [0, 0, 0], master_q=[0, 1.5, 0])
    mastered = telesync.Controller(robot, master=telesync.PaperMaster())
    with pytest.raises(ValueError, match="give master_q"):
        mastered.step(0.0, [0, 0, 0], [0, 0, 0], target=[0.2, -0.3])
    with pytest.raises(ValueError, match="obstacle 0: expected"):
        direct.step(0.0, [0, 0, 0], [0, 0, 0], target=[0.2, -0.3], obstacles=[(1.0,)])
    with pytest.raises(ValueError, match="at most 1024"):
        direct.step(0.0, [0, 0, 0], [0, 0, 0], target=[0.2, -0.3], obstacles=np.zeros((2000, 2)))
    assert direct.state["ticks"] == 0
