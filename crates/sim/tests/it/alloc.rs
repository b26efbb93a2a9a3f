//! The hot loop does not allocate: after a warm-up, stepping a world (IR, range &
//! bearing with reflections, contacts, one thread) makes no heap allocation at all.
//!
//! A counting global allocator needs `unsafe impl GlobalAlloc`: this test binary is
//! the one place the project uses `unsafe`, to measure exactly this; it only counts
//! (per thread) and forwards to the system allocator.
#![allow(unsafe_code)]

use super::common::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use wallfollow_control::{
    Braitenberg, BraitenbergParams, PursuitFollower, PursuitParams, WallFollow, WallFollowParams,
};
use wallfollow_sim::{BoxedController, IrParams, Pose, RabParams, Simulation};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: the thread-local may be gone while a thread shuts down
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards every call unchanged to the system allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

/// Allocations in each of 100 steps after 50 warm-up steps, for a k x k grid of
/// robots (a wall follower, two followers, Braitenberg vehicles), R&B on or off.
fn allocations_per_step(k: usize, rab: bool) -> Vec<u64> {
    let side = 0.25 * k as f64 + 0.25;
    let mut robots = Vec::new();
    let mut controllers: Vec<BoxedController> = Vec::new();
    for i in 0..k * k {
        let pose = Pose::new(((i % k) + 1) as f64 * 0.25, ((i / k) + 1) as f64 * 0.25, i as f64 * 0.7);
        robots.push(robot(&format!("r{i}"), pose));
        controllers.push(match i {
            0 => Box::new(WallFollow::new(WallFollowParams::default())),
            1 | 2 => Box::new(PursuitFollower::new(PursuitParams::default())),
            _ => Box::new(Braitenberg::new(BraitenbergParams::default())),
        });
    }
    let mut spec = world(vec![rect(0.0, 0.0, side, side)], robots, 0.1, 3);
    spec.ir = IrParams::default();
    spec.rab = RabParams { enabled: rab, ..RabParams::default() };
    let mut sim = Simulation::new(&spec, controllers).unwrap();
    for _ in 0..50 {
        sim.step();
    }
    let mut per_step = Vec::with_capacity(100);
    for _ in 0..100 {
        per_step.push(allocations_during(|| sim.step()));
    }
    per_step
}

#[test]
fn the_swarm_workload_does_not_allocate() {
    let a = allocations_per_step(14, false);
    assert!(a.iter().all(|&n| n == 0), "allocations per step: {a:?}");
}

#[test]
fn range_and_bearing_with_reflections_does_not_allocate() {
    let a = allocations_per_step(7, true);
    assert!(a.iter().all(|&n| n == 0), "allocations per step: {a:?}");
}
