"""MuJoCo in the loop: the MJCF slave has telesync's dynamics, and the writing example
reproduces the paper's outcomes."""

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

import telesync
from conftest import MODELS, ROOT


def full_mass_matrix(model, data):
    m = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, m)  # MuJoCo ≥ 3.4
    except TypeError:
        mujoco.mj_fullM(model, m, data.qM)
    return m


@pytest.fixture(scope="module")
def mjcf():
    model = mujoco.MjModel.from_xml_path(str(MODELS / "slave_planar3.xml"))
    return model, mujoco.MjData(model)


def test_mjcf_has_the_urdfs_parameters(mjcf):
    model, _ = mjcf
    robot = telesync.Robot.builtin("slave_planar3")
    np.testing.assert_allclose(model.dof_armature, robot.armature, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(model.dof_damping, robot.damping)
    np.testing.assert_array_equal(model.jnt_range, np.column_stack([robot.lower, robot.upper]))
    np.testing.assert_array_equal(model.actuator_ctrlrange[:, 1], robot.effort)
    np.testing.assert_allclose(model.opt.gravity, robot.gravity, rtol=0, atol=0)
    assert model.opt.timestep == 0.001


def test_mass_matrix_and_bias_equal_telesyncs_at_random_states(mjcf):
    """MuJoCo's M(q) equals Robot.mass_matrix (rotor inertia as armature in both). Robot.bias
    is C q̇ + B q̇ + G; MuJoCo's qfrc_bias is C q̇ + G, its damping is in qfrc_passive = −B q̇:
    so Robot.bias(q, v) − B v is compared with qfrc_bias, and −B v with qfrc_passive."""
    model, data = mjcf
    robot = telesync.Robot.builtin("slave_planar3")
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = rng.uniform(-2.5, 2.5, 3)
        v = rng.uniform(-5.0, 5.0, 3)
        data.qpos[:] = q
        data.qvel[:] = v
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(
            full_mass_matrix(model, data), robot.mass_matrix(q), rtol=0, atol=1e-9
        )
        damping = robot.damping * v
        np.testing.assert_allclose(data.qfrc_bias, robot.bias(q, v) - damping, rtol=0, atol=1e-9)
        np.testing.assert_allclose(data.qfrc_passive, -damping, rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            data.site("tool").xpos, robot.tool_position(q), rtol=0, atol=1e-12
        )


@pytest.fixture(scope="module")
def example():
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "mujoco_writing.py"), "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode in (0, 1), out.stderr
    return json.loads(out.stdout)


def test_no_collision_with_the_optimal_term(example):
    run = example["optimal"]
    print("optimal term: min clearance per link (m)", run["min_clearance_m"])
    assert not run["collided"]
    assert min(run["min_clearance_m"]) > 0.0


def test_link_2_hits_the_obstacle_with_tau_o_zero(example):
    run = example["pid_only"]
    print("τ_O = 0: min clearance per link (m)", run["min_clearance_m"], run["first_collision_s"])
    assert run["max_abs_tau_o_nm"] == 0.0
    assert 2 in run["collision_links"]
    assert run["min_clearance_m"][1] < 0.0


def test_error_below_10_mm_after_the_transient(example):
    for label in ("optimal", "pid_only"):
        print(label, "max error (m)", example[label]["max_error_m_after_transient"])
        assert example[label]["max_error_m_after_transient"] < 0.01


def test_joint_limits_respected(example):
    for label in ("optimal", "pid_only"):
        run = example[label]
        assert run["joint_limits_respected"]
        assert max(run["max_abs_q_rad"]) < min(run["joint_limit_rad"])


def test_example_reports_every_outcome_reproduced(example):
    assert all(example["paper_outcomes"].values()), example["paper_outcomes"]
