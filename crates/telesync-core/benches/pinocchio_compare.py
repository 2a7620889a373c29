"""Pinocchio's forward dynamics and its derivatives on telesync's 3-DOF slave, for comparison
with telesync's `forward_dynamics` benches (not part of the test suite).

Run:
    python3 -m venv /tmp/pinvenv && /tmp/pinvenv/bin/pip install pin
    /tmp/pinvenv/bin/python crates/telesync-core/benches/pinocchio_compare.py [ITERATIONS]

It times, per call (median of 5 batches of ITERATIONS calls, default 200 000):
  - pinocchio.aba: q̈ = M⁻¹ (τ − C q̇ − G), the f64 forward dynamics;
  - pinocchio.computeABADerivatives: ∂q̈/∂q, ∂q̈/∂q̇ and M⁻¹ (all 3n = 9 directions);
  - an empty Python call of the same arity, the floor the bindings cannot go below.
Times are CPU time of the process (time.process_time_ns), so a shared machine counts less.
Both Pinocchio timings include the Python-to-C++ call (argument conversion, result wrapping);
the floor says how much of each that is.

The model is models/slave_planar3.urdf with the rotor inertia of its Drake transmissions as
Pinocchio's armature (3.8e-7 kg m² × 66.9²) and gravity along −y. Pinocchio's ABA has no joint
friction: the viscous term B q̇ is subtracted from τ, which gives the same q̈. The script also
checks Pinocchio's q̈ against telesync's at one state (printed by `telesync model`).
"""

import os
import statistics
import sys
import time

import numpy as np
import pinocchio as pin

HERE = os.path.dirname(os.path.abspath(__file__))
URDF = os.path.join(HERE, "..", "..", "..", "models", "slave_planar3.urdf")
ROTOR = 3.8e-7 * 66.9**2  # kg m², reflected rotor inertia of each joint
DAMPING = 0.05  # N m s/rad


def per_call_ns(f, iterations, batches=5):
    for _ in range(min(iterations, 10_000)):
        f()
    samples = []
    for _ in range(batches):
        start = time.process_time_ns()
        for _ in range(iterations):
            f()
        samples.append((time.process_time_ns() - start) / iterations)
    return statistics.median(samples)


def main():
    iterations = int(sys.argv[1]) if len(sys.argv) > 1 else 200_000
    model = pin.buildModelFromUrdf(URDF)
    model.gravity.linear = np.array([0.0, -9.81, 0.0])
    model.armature = np.full(model.nv, ROTOR)
    data = model.createData()
    # The state of telesync's forward-dynamics benches.
    q = np.array([0.3, 0.4, 0.5])
    v = np.array([0.2, 0.15, 0.1])
    tau = np.array([0.5, 0.4, 0.3]) - DAMPING * v

    qdd = pin.aba(model, data, q, v, tau).copy()
    pin.computeABADerivatives(model, data, q, v, tau)
    print(f"pinocchio {pin.__version__}, {model.nq} joints; q̈ = {qdd}")
    print(f"∂q̈/∂q =\n{data.ddq_dq}\n∂q̈/∂q̇ =\n{data.ddq_dv}")

    def empty(a, b, c, d, e):
        return None

    floor = per_call_ns(lambda: empty(model, data, q, v, tau), iterations)
    aba = per_call_ns(lambda: pin.aba(model, data, q, v, tau), iterations)
    derivatives = per_call_ns(
        lambda: pin.computeABADerivatives(model, data, q, v, tau), iterations
    )
    print(f"empty Python call, 5 arguments: {floor:8.0f} ns")
    print(f"pinocchio.aba:                  {aba:8.0f} ns per call")
    print(f"pinocchio.computeABADerivatives:{derivatives:8.0f} ns per call (9 directions)")
    print(f"derivatives beyond aba:         {derivatives - aba:8.0f} ns")


if __name__ == "__main__":
    main()
