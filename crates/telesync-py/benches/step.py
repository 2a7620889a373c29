"""Controller.step from Python against the Rust step, on the same states (p50 of each).

The Rust figure is `controller_step_ns` of `telesync.run` (the experiment times each step, the
master's target included, in the same release build); the Python figure times
`Controller.step(t, q, v, master_q=..., obstacles=..., ...)` on the states that run logged
(the first 20 s: the loop settles, the obstacle is seen but far), with numpy arrays in.

    python crates/telesync-py/benches/step.py [--repeat 3]
"""

import argparse
import json
import platform
import time

import numpy as np

import telesync


def python_step_ns(scenario, log, seconds):
    controller = telesync.Controller(scenario.robot(), scenario.controller_params(), master=scenario.master())
    ticks = round(seconds / scenario.period)
    q = np.column_stack([log[f"q{i + 1}"] for i in range(3)])[:ticks].copy()
    v = np.column_stack([log[f"v{i + 1}"] for i in range(3)])[:ticks].copy()
    master = [scenario.master_q(k * scenario.period) for k in range(ticks)]
    obstacles = [np.array([[log["obstacle1_true_x"][k], log["obstacle1_true_y"][k]]]) for k in range(ticks)]
    radius = scenario.obstacle_radii
    times = np.empty(ticks)
    clock = time.perf_counter_ns
    step = controller.step
    for k in range(ticks):
        t = k * scenario.period
        started = clock()
        step(t, q[k], v[k], master_q=master[k], obstacles=obstacles[k], obstacle_radius=radius, obstacle_stamp=t)
        times[k] = clock() - started
    return float(np.median(times)), float(np.percentile(times, 99))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args()
    scenario = telesync.Scenario()
    rows = []
    for _ in range(args.repeat):
        summary, log = telesync.run(scenario, optimal=True, camera="true_position")
        rust = summary["controller_step_ns"]["p50"]
        py50, py99 = python_step_ns(scenario, log, args.seconds)
        rows.append({"rust_p50_ns": rust, "python_p50_ns": py50, "python_p99_ns": py99,
                     "overhead_p50_ns": py50 - rust})
        print(f"Rust step p50 {rust / 1e3:.2f} µs; Controller.step from Python p50 {py50 / 1e3:.2f} µs "
              f"(p99 {py99 / 1e3:.2f} µs): {(py50 - rust) / 1e3:+.2f} µs")
    best = sorted(rows, key=lambda r: r["overhead_p50_ns"])[len(rows) // 2]
    print(json.dumps({"machine": platform.processor() or platform.machine(), "median_run": best}))


if __name__ == "__main__":
    main()
