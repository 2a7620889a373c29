//! A control step allocates nothing on the heap with the safety layer acting: the limit guard
//! braking (its model-based path) and the monitor resetting the optimal term (counted, on the
//! stepping thread only, by a global allocator in this test).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use telesync_core::control::{ControlInput, Controller, ControllerParams, StepStatus, TaskTarget};
use telesync_core::planar::{paper_slave, uniform_chain};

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
