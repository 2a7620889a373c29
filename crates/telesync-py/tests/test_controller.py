"""The controller from Python: the target given directly or through the paper's master, the
obstacle forms, the switches and the parameters."""

import numpy as np
import pytest

import telesync

Q = np.array([0.2, 0.5, -0.3])
V = np.array([0.1, -0.2, 0.05])


def test_direct_target_equals_the_masters_target():
    """With master=None the step takes the slave's target; fed the target the master produced
    (position and estimated velocity), it gives the master-driven controller's torque."""
    robot = telesync.Robot.builtin("slave_planar3")
    params = telesync.ControllerParams.paper(3)
    mastered = telesync.Controller(robot, params, master=telesync.PaperMaster())
    direct = telesync.Controller(robot, params)
    for k in range(20):
        t = 0.002 * k
        mq = [0.0, 1.5 + 0.01 * k, 0.05 * k]
        a = mastered.step(t, Q, V, master_q=mq, obstacles=np.array([[0.03, -0.28]]), obstacle_radius=0.02)
        b = direct.step(t, Q, V, target=a.target, target_velocity=a.target_velocity,
                        obstacles=[(0.03, -0.28, 0.0)], obstacle_radius=[0.02])
        np.testing.assert_array_equal(a.tau, b.tau)
    assert np.any(a.tau_o != 0.0) and np.any(a.target_velocity != 0.0)
    # The master map: 0.75 · (x_M, y_M) + (0.05, −0.1).
    xm = telesync.PaperMaster().tool_position(mq)
    np.testing.assert_allclose(a.target, 0.75 * xm[:2] + [0.05, -0.1], rtol=0, atol=1e-15)


def test_result_fields_and_limits():
    robot = telesync.Robot.builtin("slave_planar3")
    c = telesync.Controller(robot)
    r = c.step(0.0, [0, 0, 0], [0, 0, 0], target=[0.3, -0.1], obstacles=[(0.03, -0.40)], obstacle_radius=0.02)
    assert r.tau.shape == (3,) and r.error.shape == (2,) and r.clearance.shape == (3,)
    assert np.all(np.abs(r.tau) <= robot.effort) and r.saturated_joints > 0
    d = r.to_dict()
    assert set(d) >= {"tau", "tau_o", "error", "tool", "clearance", "objective", "gradient",
                      "saturated_joints", "limit_violation", "max_abs_sensitivity",
                      "sensitivity_clamped", "obstacles_used", "obstacles_rejected"}
    assert d["obstacles_used"] == 1 and not r.limit_violation
    np.testing.assert_allclose(r.error, np.array([0.3, -0.1]) - r.tool, rtol=0, atol=1e-15)
    # At q = 0 link 2 runs from (0, −0.2) to (0, −0.35) and link 3 on to (0, −0.452):
    # clearance = distance to the segment − obstacle radius − link half-width (0.01 m).
    assert r.clearance[2] == pytest.approx(0.03 - 0.02 - 0.01, abs=1e-12)
    expected = np.hypot(0.03, 0.05) - 0.02 - 0.01
    assert r.clearance[1] == pytest.approx(expected, abs=1e-12)
    with pytest.raises(AttributeError):
        r.no_such_field
    past = c.step(0.002, [2.7, 0, 0], [0, 0, 0], target=[0.3, -0.1])
    assert past.limit_violation


def test_optimal_term_switch_and_reset():
    robot = telesync.Robot.builtin("slave_planar3")
    c = telesync.Controller(robot)
    for k in range(10):
        c.step(0.002 * k, Q, V, target=[0.2, -0.3], obstacles=[(0.0, -0.3)])
    assert np.any(c.state["tau_o"] != 0.0) and np.any(c.state["S"] != 0.0)
    assert c.state["S"].shape == (2 * 3 + 2, 3)
    c.set_optimal_term(False)
    assert not c.optimal_term and np.all(c.state["tau_o"] == 0.0)
    r = c.step(0.02, Q, V, target=[0.2, -0.3], obstacles=[(0.0, -0.3)])
    assert np.all(r.tau_o == 0.0)
    c.reset()
    s = c.state
    assert s["ticks"] == 0 and np.all(s["q_i"] == 0.0) and np.all(s["S"] == 0.0)


def test_params_overrides_and_repr():
    p = telesync.ControllerParams.paper(3, kp=800.0, gamma=[0.1, 0.2, 0.3], obstacle_distance="closest_point")
    assert p.kp == [800.0, 800.0] and p.gamma == [0.1, 0.2, 0.3]
    assert p.obstacle_distance == "closest_point" and p.period == 0.002
    assert "kp=[800.0, 800.0]" in repr(p) and "obstacle_distance='closest_point'" in repr(p)
    spatial = p.replace(task_axes=[0, 1, 2], kp=1000.0, kd=70.0, ki=50.0, master_offset=0.0)
    assert spatial.kp == [1000.0] * 3 and spatial.master_offset == [0.0] * 3
    from_scenario = telesync.ControllerParams.from_scenario(telesync.default_scenario(), mu=0.02)
    assert from_scenario.mu == [0.02] * 3
    assert from_scenario.replace(mu=0.01) == telesync.ControllerParams.paper(3)


def test_scenario_target_and_obstacles_follow_the_script():
    s = telesync.Scenario()
    assert s.duration == 60.0 and s.period == 0.002 and s.camera_rate == 10.0
    # Held still for 3 s at the master's initial pose (0.26, −0.25): target 0.75·X + offset.
    np.testing.assert_allclose(s.target(1.0), [0.75 * 0.26 + 0.05, -0.75 * 0.25 - 0.1], atol=1e-12)
    np.testing.assert_allclose(s.obstacles(10.0), [[-0.30, -0.28, 0.0]], atol=1e-15)
    np.testing.assert_allclose(s.obstacles(30.0), [[0.03, -0.28, 0.0]], atol=1e-15)
    np.testing.assert_array_equal(s.obstacle_radii, [0.02])
    m = s.master()
    np.testing.assert_allclose(
        s.target(30.0), 0.75 * m.tool_position(s.master_q(30.0))[:2] + [0.05, -0.1], atol=1e-15
    )


def test_tau_out_receives_the_torque_in_place():
    """`tau_out` (MuJoCo's data.ctrl, say) gets the step's torque, the same array object."""
    robot = telesync.Robot.builtin("slave_planar3")
    a, b = telesync.Controller(robot), telesync.Controller(robot)
    out = np.zeros(3)
    for k in range(5):
        r = a.step(0.002 * k, Q, V, target=[0.2, -0.3], obstacles=[(0.0, -0.3)], tau_out=out)
        s = b.step(0.002 * k, Q, V, target=[0.2, -0.3], obstacles=[(0.0, -0.3)])
        np.testing.assert_array_equal(out, r.tau)
        np.testing.assert_array_equal(out, s.tau)
    assert np.any(out != 0.0)
    view = np.zeros((2, 3))[1]  # a row view is written through
    a.step(0.012, Q, V, target=[0.2, -0.3], tau_out=view)
    assert np.any(view != 0.0)


@pytest.mark.parametrize(
    "out, message",
    [
        (np.zeros(2), "2 entries, the robot has 3 joints"),
        (np.zeros(3, dtype=np.float32), "float64 numpy array of 3 entries"),
        ([0.0, 0.0, 0.0], "float64 numpy array of 3 entries"),
        (np.zeros(6)[::2], "tau_out"),
    ],
)
def test_bad_tau_out_is_refused_before_the_step(out, message):
    c = telesync.Controller(telesync.Robot.builtin("slave_planar3"))
    with pytest.raises(ValueError, match=message):
        c.step(0.0, Q, V, target=[0.2, -0.3], tau_out=out)
    assert c.state["ticks"] == 0
    frozen = np.zeros(3)
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="tau_out: not writable"):
        c.step(0.0, Q, V, target=[0.2, -0.3], tau_out=frozen)
    assert c.state["ticks"] == 0


def test_every_field_is_an_attribute_with_its_dict_value():
    robot = telesync.Robot.builtin("slave_planar3")
    r = telesync.Controller(robot).step(0.0, Q, V, target=[0.2, -0.3], obstacles=[(0.0, -0.3)])
    d = r.to_dict()
    assert len(d) == 26
    for name, value in d.items():
        assert np.array_equal(getattr(r, name), value), name
    assert r.status == "normal" and r.reset_reason is None
    assert r.guard_command_scale == 1.0 and r.optimal_term_resets == 0
    assert set(dir(r)) >= set(d)


def test_scenario_paths_equal_the_calls_at_each_time():
    s = telesync.Scenario()
    times = np.array([0.0, 1.0, 10.0, 25.47, 30.0, 59.998])
    master = s.master_q_path(times)
    targets = s.target_path(times)
    obstacles = s.obstacle_path(times)
    assert master.shape == (6, 3) and targets.shape == (6, 2) and obstacles.shape == (6, 1, 3)
    for k, t in enumerate(times):
        np.testing.assert_array_equal(master[k], s.master_q(t))
        np.testing.assert_array_equal(targets[k], s.target(t))
        np.testing.assert_array_equal(obstacles[k], s.obstacles(t))
    with pytest.raises(ValueError, match=r"times\[1\] is not finite"):
        s.obstacle_path([0.0, np.nan])
    assert s.obstacle_path([]).shape == (0, 1, 3)
