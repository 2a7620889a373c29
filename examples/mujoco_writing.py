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
    python examples/mujoco_writing.py --bench 5  # median wall and CPU time of 5 repetitions

Clearance of a link: distance from the obstacle's true centre to the link segment (MuJoCo's
state) minus the obstacle radius and the link half-width; below zero is a collision.
"""

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

import telesync

MODEL = Path(__file__).resolve().parents[1] / "models" / "slave_planar3.xml"
LINK_SITES = ("link1_end", "link2_end", "link3_end")


def segment_distance(px, py, ax, ay, bx, by):
    """Distance (m) from points p to the segments a-b, in the x-y plane of the arm (arrays of
    the same shape; a segment of zero length is its point a)."""
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    length2 = abx * abx + aby * aby
    u = np.zeros_like(length2)
    np.divide(apx * abx + apy * aby, length2, out=u, where=length2 != 0.0)
    u = np.minimum(1.0, np.maximum(0.0, u))
    dx, dy = apx - u * abx, apy - u * aby
    return np.sqrt(dx * dx + dy * dy)


def held_readings(path):
    """The master's readings with each gap (a NaN row: out of reach) holding the last reading."""
    valid = ~np.isnan(path).any(axis=1)
    if not valid[0]:
        raise ValueError("the master is out of reach at t = 0")
    last = np.maximum.accumulate(np.where(valid, np.arange(len(path)), 0))
    return path[last]


def clearances(ends, truth, margin):
    """True clearance of each link at each tick (ticks × links, m): the distance from each
    obstacle's centre to the link segment minus the obstacle radius and the link half-width,
    the nearest obstacle's. `ends`: link far ends (ticks × links × 3, m; link 1 starts at the
    base, at the origin); `truth`: obstacle centres (ticks × k × 3, m); `margin`: k radii plus
    the half-width (m)."""
    starts = np.concatenate([np.zeros_like(ends[:, :1]), ends[:, :-1]], axis=1)
    c = np.full(ends.shape[:2], math.inf)
    for j, r in enumerate(margin):
        px, py = truth[:, j, 0:1], truth[:, j, 1:2]
        d = segment_distance(px, py, starts[..., 0], starts[..., 1], ends[..., 0], ends[..., 1])
        c = np.minimum(c, d - r)
    return c


def run(scenario, optimal):
    """One 60 s run with MuJoCo as the plant; returns its measurements.

    The loop does per tick only what must happen in order: the camera frame when one is due,
    the controller's step (the torque written straight into MuJoCo's `data.ctrl`) and MuJoCo's
    steps; it records the state it needs into preallocated arrays. The master's readings and
    the obstacles' paths are computed for every tick before the loop, in one call each; the
    clearances and extremes after it, over the recorded arrays."""
    model = mujoco.MjModel.from_xml_path(str(MODEL))
    data = mujoco.MjData(model)
    params = scenario.controller_params().replace(optimal_term=optimal)
    controller = telesync.Controller(scenario.robot(), params, master=scenario.master())
    period = scenario.period
    substeps = round(period / model.opt.timestep)
    assert abs(substeps * model.opt.timestep - period) < 1e-12
    sites = np.array([model.site(name).id for name in LINK_SITES])
    radii = scenario.obstacle_radii
    margin = (radii + params.link_radius).tolist()
    limit = np.array(params.joint_limit)
    center = np.array(params.joint_center)

    # Timed: everything the run does from here to its measurements.
    started, cpu = time.perf_counter(), time.process_time()
    ticks = round(scenario.duration / period)
    times = np.arange(ticks) * period
    master_q = held_readings(scenario.master_q_path(times))
    truth = scenario.obstacle_path(times)
    # What the loop records, one row per tick.
    site_log = np.empty((ticks, model.nsite, 3))
    q_log = np.empty((ticks, model.nq))
    error = np.empty(ticks)
    tau_o = np.empty((ticks, model.nu))
    sensitivity = np.empty(ticks)
    saturated = np.empty(ticks, dtype=np.int64)

    # MuJoCo's arrays are views into its state: taken once, read and written every tick.
    qpos, qvel, ctrl, site_xpos, mocap_pos = data.qpos, data.qvel, data.ctrl, data.site_xpos, data.mocap_pos
    qpos[:] = scenario.initial_q
    qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    frame_period = 1.0 / scenario.camera_rate
    next_frame = 0
    held, stamp = truth[0], 0.0
    step, mj_step = controller.step, mujoco.mj_step
    for k, t in enumerate(times.tolist()):
        if t + 1e-9 >= next_frame * frame_period:
            held, stamp = truth[k], t
            mocap_pos[0] = held[0]
            next_frame += 1
        site_log[k] = site_xpos
        q_log[k] = qpos
        result = step(t, qpos, qvel, master_q=master_q[k], obstacles=held, obstacle_radius=radii,
                      obstacle_stamp=stamp, tau_out=ctrl)
        error[k] = result.error_norm
        tau_o[k] = result.tau_o
        sensitivity[k] = result.max_abs_sensitivity
        saturated[k] = result.saturated_joints
        mj_step(model, data, substeps)

    clearance = clearances(site_log[:, sites], truth, margin)
    hit = clearance < 0.0
    collided = bool(hit.any())
    max_abs_q = np.max(np.abs(q_log - center), axis=0, initial=0.0)
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    return {
        "optimal_term": optimal,
        "max_error_m_after_transient": float(np.max(error[times >= scenario.transient], initial=0.0)),
        "min_clearance_m": clearance.min(axis=0).tolist(),
        "collided": collided,
        "first_collision_s": float(times[np.argmax(hit.any(axis=1))]) if collided else None,
        "collision_links": [i + 1 for i in np.flatnonzero(hit.any(axis=0)).tolist()],
        "max_abs_q_rad": max_abs_q.tolist(),
        "joint_limit_rad": limit.tolist(),
        "joint_limits_respected": bool(np.all(max_abs_q < limit)),
        "max_abs_tau_o_nm": float(np.max(np.abs(tau_o), initial=0.0)),
        "max_abs_sensitivity": float(np.max(sensitivity, initial=0.0)),
        "saturated_ticks": int(np.count_nonzero(saturated)),
        "wall_s": wall,
        "cpu_s": cpu,
        "real_time_factor": scenario.duration / wall,
        "cpu_real_time_factor": scenario.duration / cpu,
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


TIMINGS = ("wall_s", "cpu_s", "real_time_factor", "cpu_real_time_factor")


def plant_only_cpu(scenario):
    """CPU time (s) of MuJoCo alone over one run's steps (the arm at rest, no torque): the part
    of a run's time that is not the loop's."""
    model = mujoco.MjModel.from_xml_path(str(MODEL))
    data = mujoco.MjData(model)
    data.qpos[:] = scenario.initial_q
    steps = round(scenario.duration / model.opt.timestep)
    cpu = time.process_time()
    mujoco.mj_step(model, data, steps)
    return time.process_time() - cpu


def bench(scenario, repeat):
    """Times `repeat` repetitions of both runs; checks that every repetition measured the same
    outcomes; returns the median timings and the machine's load."""
    load = os.getloadavg()
    runs = {"optimal": [], "pid_only": []}
    for _ in range(repeat):
        runs["optimal"].append(run(scenario, optimal=True))
        runs["pid_only"].append(run(scenario, optimal=False))
    report = {"repeat": repeat, "load_average_1_5_15_min": [load, os.getloadavg()]}
    for label, results in runs.items():
        outcomes_only = [{k: v for k, v in r.items() if k not in TIMINGS} for r in results]
        if any(o != outcomes_only[0] for o in outcomes_only):
            raise RuntimeError(f"{label}: the repetitions measured different outcomes")
        report[label] = {k: float(np.median([r[k] for r in results])) for k in TIMINGS}
    report["mujoco_only_cpu_s"] = plant_only_cpu(scenario)
    return report


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--bench", type=int, metavar="N", default=0,
                        help="time N repetitions of both runs: median wall and CPU time, load")
    args = parser.parse_args(argv)
    scenario = telesync.Scenario()
    if args.bench > 0:
        report = bench(scenario, args.bench)
        if args.json:
            print(json.dumps(report))
        else:
            loads = " → ".join(", ".join(f"{x:.2f}" for x in l) for l in report["load_average_1_5_15_min"])
            print(f"{os.cpu_count()} CPUs, load average {loads}; median of {args.bench}:")
            for label in ("optimal", "pid_only"):
                r = report[label]
                print(f"  {label}: {r['wall_s']:.2f} s wall ({r['real_time_factor']:.1f}× real time), "
                      f"{r['cpu_s']:.2f} s CPU ({r['cpu_real_time_factor']:.1f}× real time on CPU)")
            print(f"  MuJoCo alone over the same steps: {report['mujoco_only_cpu_s']:.2f} s CPU")
        return 0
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
