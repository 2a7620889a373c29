//! A control step allocates nothing on the heap, also with the safety layer acting (counted, on
//! the stepping thread only, by a global allocator in this test).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::Vector3;
use telesync_core::control::{
    ControlInput, Controller, ControllerParams, ObstacleObservation, StepStatus, TaskTarget,
};
use telesync_core::robots::{paper_slave, uniform_chain};

struct Counting;
thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_controller_step_allocates_nothing() {
    use telesync_core::control::SensitivityScheme;
    // With and without the null-space damping (its own path through τ_c and the stiff part).
    let cases = [
        (paper_slave(), SensitivityScheme::ImplicitExplicit, 0.0),
        (paper_slave(), SensitivityScheme::ImplicitTrapezoid, 0.0),
        (uniform_chain(14), SensitivityScheme::ImplicitExplicit, 0.0),
        (uniform_chain(14), SensitivityScheme::ImplicitTrapezoid, 0.0),
        (paper_slave(), SensitivityScheme::ImplicitExplicit, 2.0),
        (uniform_chain(14), SensitivityScheme::ImplicitTrapezoid, 2.0),
    ];
    for (slave, scheme, null_space_damping) in cases {
        let n = slave.dof();
        let mut ctrl = Controller::new(
            slave,
            ControllerParams {
                sensitivity_scheme: scheme,
                null_space_damping,
                ..ControllerParams::paper(n)
            },
        )
        .unwrap();
        let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
        let v = vec![0.01; n];
        let obstacles = [ObstacleObservation {
            position: Vector3::new(0.05, -0.2, 0.0),
            radius: 0.02,
            stamp: 0.0,
        }];
        let mut input = ControlInput {
            time: 0.0,
            q: &q,
            v: &v,
            target: TaskTarget::still([0.2, -0.3, 0.0]),
            obstacles: &obstacles,
        };
        ctrl.step(&input).unwrap();
        let before = allocations();
        for k in 1..200 {
            input.time = k as f64 * 0.002;
            ctrl.step(&input).unwrap();
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{n} joints, {scheme:?}, K_N = {null_space_damping}: {} allocations in 199 steps",
            after - before
        );
    }
}

/// With the safety layer acting: the limit guard braking (its model-based path) and the
/// monitor resetting the optimal term.
#[test]
fn a_guarded_step_and_a_reset_allocate_nothing() {
    for slave in [paper_slave(), uniform_chain(14)] {
        let n = slave.dof();
        // S clamped on every tick: the monitor resets the optimal term after 50 ms.
        let params = ControllerParams {
            sensitivity_limit: 1e-9,
            ..ControllerParams::paper(n)
        };
        let mut ctrl = Controller::new(slave, params).unwrap();
        // Every joint 0.1 rad inside its inner line, moving outwards at 3 rad/s: the guard brakes.
        let q = vec![2.45; n];
        let v = vec![3.0; n];
        let mut input = ControlInput {
            time: 0.0,
            q: &q,
            v: &v,
            target: TaskTarget::still([0.2, -0.3, 0.0]),
            obstacles: &[],
        };
        ctrl.step(&input).unwrap();
        let before = allocations();
        let (mut guarded, mut resets) = (0, 0);
        for k in 1..100 {
            input.time = k as f64 * 0.002;
            let report = ctrl.step(&input).unwrap();
            guarded += (report.guarded_joints > 0) as usize;
            resets += matches!(report.status, StepStatus::OptimalTermReset(_)) as usize;
        }
        let after = allocations();
        assert!(
            guarded == 99 && resets > 0,
            "{n} joints: guard {guarded}, resets {resets}"
        );
        assert_eq!(
            after - before,
            0,
            "{n} joints: {} allocations in 99 steps",
            after - before
        );
    }
}
