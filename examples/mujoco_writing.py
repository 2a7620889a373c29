"""The paper's writing experiment with MuJoCo as the plant and telesync's controller in the loop.

MuJoCo integrates the slave (models/slave_planar3.xml, the parameters of slave_planar3.urdf) at
1 ms with RK4; telesync's controller runs every 2 ms and its torque is held for the two MuJoCo
steps in between. The master's motion (the operator writing "meca") and the obstacle's path come
from the default scenario (`telesync.Scenario()`); the controller sees the obstacle through a
true-position camera at the scenario's frame rate (10 Hz), each frame held until the next.

Both runs of the paper: with the optimal term, and with τ_O = 0. It prints one line per run and
the paper's three outcomes as measured here:

    python examples/mujoco_writing.py            # needs `pip install ./crates/telesync-py mujoco`
    python examples/mujoco_writing.py --json     # the measurements as one JSON object

Clearance of a link: distance from the obstacle's true centre to the link segment (MuJoCo's
state) minus the obstacle radius and the link half-width; below zero is a collision.
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

import telesync

MODEL = Path(__file__).resolve().parents[1] / "models" / "slave_planar3.xml"
LINK_SITES = ("link1_end", "link2_end", "link3_end")


def segment_distance(px, py, ax, ay, bx, by):
    """Distance (m) from point p to the segment a-b, in the x-y plane of the arm."""
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    length2 = abx * abx + aby * aby
    u = 0.0 if length2 == 0.0 else min(1.0, max(0.0, (apx * abx + apy * aby) / length2))
    dx, dy = apx - u * abx, apy - u * aby
    return math.sqrt(dx * dx + dy * dy)


def run(scenario, optimal):
    """One 60 s run with MuJoCo as the plant; returns its measurements."""
    model = mujoco.MjModel.from_xml_path(str(MODEL))
    data = mujoco.MjData(model)
    params = scenario.controller_params().replace(optimal_term=optimal)
    controller = telesync.Controller(scenario.robot(), params, master=scenario.master())
    substeps = round(scenario.period / model.opt.timestep)
    assert abs(substeps * model.opt.timestep - scenario.period) < 1e-12
    sites = [model.site(name).id for name in LINK_SITES]
    radii = scenario.obstacle_radii
    link_radius = params.link_radius
    limit = np.array(params.joint_limit)
    center = np.array(params.joint_center)

    # MuJoCo's arrays are views into its state: taken once, read and written every tick.
    qpos, qvel, ctrl, site_xpos = data.qpos, data.qvel, data.ctrl, data.site_xpos
    qpos[:] = scenario.initial_q
    qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    master_q = scenario.master_q(0.0)
    frame_period = 1.0 / scenario.camera_rate
    next_frame = 0
    held, stamp = scenario.obstacles(0.0), 0.0

    n = len(LINK_SITES)
    min_clearance = [math.inf] * n
    first_collision, collided_links = None, set()
    max_error, max_tau_o, max_s, saturated_ticks = 0.0, 0.0, 0.0, 0
    max_abs_q = [0.0] * n
    center = center.tolist()
    margin = [r + link_radius for r in radii.tolist()]
    ticks = round(scenario.duration / scenario.period)
    started, cpu = time.perf_counter(), time.process_time()
    for k in range(ticks):
        t = k * scenario.period
        if t + 1e-9 >= next_frame * frame_period:
            held, stamp = scenario.obstacles(t), t
            data.mocap_pos[0] = held[0]
            next_frame += 1
        reading = scenario.master_q(t)
        if reading is not None:
            master_q = reading
        # The true scene at this tick, from MuJoCo's state (plain floats: a few numbers).
        truth = [(x, y, r) for (x, y, _), r in zip(scenario.obstacles(t).tolist(), margin)]
        ends = site_xpos.tolist()
        ax, ay = 0.0, 0.0
        for i in range(n):
            bx, by, _ = ends[sites[i]]
            c = math.inf
            for x, y, r in truth:
                c = min(c, segment_distance(x, y, ax, ay, bx, by) - r)
            ax, ay = bx, by
            if c < min_clearance[i]:
                min_clearance[i] = c
                if c < 0.0:
                    collided_links.add(i + 1)
                    if first_collision is None:
                        first_collision = t
        for i, x in enumerate(qpos.tolist()):
            x = abs(x - center[i])
            if x > max_abs_q[i]:
                max_abs_q[i] = x

        result = controller.step(
            t,
            qpos,
            qvel,
            master_q=master_q,
            obstacles=held,
            obstacle_radius=radii,
            obstacle_stamp=stamp,
        )
        ctrl[:] = result.tau
        if t >= scenario.transient:
            max_error = max(max_error, result.error_norm)
        max_tau_o = max(max_tau_o, max(map(abs, result.tau_o.tolist())))
        max_s = max(max_s, result.max_abs_sensitivity)
        saturated_ticks += result.saturated_joints > 0
        for _ in range(substeps):
            mujoco.mj_step(model, data)
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    return {
        "optimal_term": optimal,
        "max_error_m_after_transient": max_error,
        "min_clearance_m": min_clearance,
        "collided": first_collision is not None,
        "first_collision_s": first_collision,
        "collision_links": sorted(collided_links),
        "max_abs_q_rad": max_abs_q,
        "joint_limit_rad": limit.tolist(),
        "joint_limits_respected": bool(np.all(np.array(max_abs_q) < limit)),
        "max_abs_tau_o_nm": max_tau_o,
        "max_abs_sensitivity": max_s,
        "saturated_ticks": saturated_ticks,
        "wall_s": wall,
        "cpu_s": cpu,
        "real_time_factor": scenario.duration / wall,
    }


def outcomes(optimal, pid_only):
    """The paper's three claims, as these two runs measured them."""
    return {
        "error_below_10mm": optimal["max_error_m_after_transient"] < 0.01
        and pid_only["max_error_m_after_transient"] < 0.01,
        "no_collision_with_optimal_term": not optimal["collided"],
        "link2_collides_with_tau_o_zero": 2 in pid_only["collision_links"],
        "joint_limits_respected": optimal["joint_limits_respected"]
        and pid_only["joint_limits_respected"],
    }


def describe(label, r):
    clearances = ", ".join(f"{1e3 * c:+.1f}" for c in r["min_clearance_m"])
    collision = (
        f"COLLISION of link(s) {r['collision_links']} first at {r['first_collision_s']:.2f} s"
        if r["collided"]
        else "no collision"
    )
    return (
        f"{label}: max error after transient {1e3 * r['max_error_m_after_transient']:.2f} mm; "
        f"min clearance per link (mm) [{clearances}]; {collision}; "
        f"max |q| {max(r['max_abs_q_rad']):.2f} rad (limit {min(r['joint_limit_rad']):.3f}); "
        f"max |τ_O| {r['max_abs_tau_o_nm']:.3f} N·m; max |S| {r['max_abs_sensitivity']:.2f}; "
        f"{r['wall_s']:.2f} s wall ({r['real_time_factor']:.0f}× real time, {r['cpu_s']:.2f} s CPU)"
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    scenario = telesync.Scenario()
    optimal = run(scenario, optimal=True)
    pid_only = run(scenario, optimal=False)
    claims = outcomes(optimal, pid_only)
    if args.json:
        print(json.dumps({"optimal": optimal, "pid_only": pid_only, "paper_outcomes": claims}))
    else:
        print(f"{scenario.name} under MuJoCo {mujoco.__version__}, plant 1 ms RK4, controller 2 ms")
        print(describe("optimal term on", optimal))
        print(describe("τ_O = 0        ", pid_only))
        for name, held in claims.items():
            print(f"  {'reproduced' if held else 'NOT reproduced'}: {name.replace('_', ' ')}")
    return 0 if all(claims.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
