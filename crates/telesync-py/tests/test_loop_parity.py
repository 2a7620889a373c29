"""A loop driven from Python (telesync's plant, controller and the scenario's master and
obstacles) gives the torques of the Rust experiment, to 1e-12 over its first 2 s."""

import numpy as np

import telesync

SECONDS = 2.0


def python_loop(scenario):
    """The experiment's tick loop, written in Python: ideal encoders, a true-position camera at
    the scenario's frame rate with no latency, the torque held over the plant's substeps."""
    robot = scenario.robot()
    controller = telesync.Controller(robot, scenario.controller_params(), master=scenario.master())
    plant = telesync.Plant(robot, scenario.initial_q)
    master_q = scenario.master_q(0.0)
    frame_period = 1.0 / scenario.camera_rate
    next_frame, held, stamp = 0, None, 0.0
    torques = []
    for k in range(round(SECONDS / scenario.period)):
        t = k * scenario.period
        if t + 1e-9 >= next_frame * frame_period:
            held, stamp = scenario.obstacles(t), t
            next_frame += 1
        reading = scenario.master_q(t)
        if reading is not None:
            master_q = reading
        result = controller.step(
            t,
            plant.q,
            plant.v,
            master_q=master_q,
            obstacles=held,
            obstacle_radius=scenario.obstacle_radii,
            obstacle_stamp=stamp,
        )
        torques.append(result.tau)
        plant.advance(result.tau, scenario.period, scenario.substeps)
    return np.array(torques)


def test_python_loop_gives_the_rust_runs_torques():
    scenario = telesync.Scenario()
    _, log = telesync.run(scenario, optimal=True, camera="true_position")
    ticks = round(SECONDS / scenario.period)
    rust = np.column_stack([log[f"tau{i + 1}"][:ticks] for i in range(3)])
    python = python_loop(scenario)
    assert python.shape == rust.shape == (ticks, 3)
    # The loop saturates at first and then settles: the comparison covers both regimes.
    assert np.max(np.abs(rust)) >= 9.99 and np.max(np.abs(rust[-100:])) < 5.0
    np.testing.assert_allclose(python, rust, rtol=0, atol=1e-12)
    log_tau_o = np.column_stack([log[f"tau_o{i + 1}"][:ticks] for i in range(3)])
    assert np.max(np.abs(log_tau_o)) > 0.0  # the optimal term is part of what is compared


def test_run_returns_the_summary_and_the_log_columns():
    summary, log = telesync.run(optimal=False, camera="true_position")
    assert summary["optimal_term"] is False and summary["camera"] == "true_position"
    assert summary["max_abs_tau_o_nm"] == 0.0
    ticks = summary["ticks"]
    expected = ["t", "q1", "q2", "q3", "v1", "v2", "v3", "target_x", "target_y", "tool_x",
                "tool_y", "error_x", "error_y", "tau1", "tau2", "tau3", "tau_o1", "tau_o2",
                "tau_o3", "obstacle1_measured_x", "obstacle1_measured_y", "obstacle1_true_x",
                "obstacle1_true_y", "clearance1", "clearance2", "clearance3", "objective"]
    assert list(log) == expected
    assert all(log[name].shape == (ticks,) for name in expected)
    np.testing.assert_allclose(log["t"][1] - log["t"][0], 0.002, rtol=1e-12)
    # The PID-only run collides with link 2, as `telesync run` reports it.
    assert 2 in summary["collision_links"]
    assert np.min(log["clearance2"]) < 0.0
