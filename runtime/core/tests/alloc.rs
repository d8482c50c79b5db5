//! Zero heap allocations per tick in steady state, for every target: a counting global
//! allocator wraps the system one, and N ticks of a running skill (and of a BT idling after
//! its goal holds) must not allocate at all.
//!
//! One test function only: the counter is global, and tests in one binary run in parallel.

// Implementing `GlobalAlloc` needs `unsafe impl`; it only forwards to the system allocator.
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use common::*;
use policyc_runtime::{NoTrace, RunConfig, Scenario, Session, Step, SymbolicWorld};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const STEADY_TICKS: u64 = 1_000;

/// Allocations made by `STEADY_TICKS` ticks after `warm_up` ticks of `target` on `case`.
fn allocations(case: &Compiled, target: &str, scenario: &str, warm_up: u64) -> (u64, u64) {
    let scenario = Scenario::parse(scenario, &case.model).expect("scenario");
    let mut world = SymbolicWorld::new(&case.model, &scenario, 0);
    let config = RunConfig { max_ticks: u64::MAX, ..RunConfig::default() };
    let mut session = Session::new(&case.policy(target), &case.model, &world, &config).expect("binds");
    for _ in 0..warm_up {
        assert!(matches!(session.step(&mut world, &mut NoTrace), Step::Continue(_)));
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..STEADY_TICKS {
        let step = session.step(&mut world, &mut NoTrace);
        assert!(matches!(step, Step::Continue(_)), "{target}: the run ended in steady state");
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    (after - before, session.ticks())
}

#[test]
fn steady_state_ticks_allocate_nothing() {
    // The first MoveTo never finishes: every tick walks to it and polls it.
    let forever = "durations = { MoveTo = 1000000000 }\n";
    let (recharge_model, recharge_bt) = recharge_model_and_bt();
    let (many_model, many_bt) = many_goals(50);
    let cases = [
        Compiled::new("baseline", baseline_model(), baseline_bt()),
        Compiled::new("recharge", recharge_model, recharge_bt),
        Compiled::new("50 goals", many_model, many_bt),
    ];
    for case in &cases {
        for target in TARGETS {
            let (count, ticks) = allocations(case, target, forever, 3);
            assert_eq!(
                count, 0,
                "{}: {target}: {count} allocations in {STEADY_TICKS} steady ticks",
                case.name
            );
            assert_eq!(ticks, 3 + STEADY_TICKS);
        }
    }
    // A BT whose goal holds keeps ticking while a disturbance is pending: idle ticks are free too.
    let idle = "[[event]]\ntick = 100000\nclear = \"ObjectAt(cube, delivery)\"\n";
    let (count, _) = allocations(&cases[0], "bt", idle, 20);
    assert_eq!(count, 0, "idle BT ticks allocated {count} times");
    let (count, _) = allocations(&cases[0], "hfsm", idle, 20);
    assert_eq!(count, 0, "idle HFSM ticks allocated {count} times");

    // The counter works: a traced run of the same ticks does allocate (event strings).
    let scenario = Scenario::parse(forever, &cases[0].model).expect("scenario");
    let mut world = SymbolicWorld::new(&cases[0].model, &scenario, 0);
    let mut session =
        Session::new(&cases[0].policy("fsm"), &cases[0].model, &world, &RunConfig::default()).expect("binds");
    let mut trace = policyc_runtime::MemoryTrace::default();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..10 {
        session.step(&mut world, &mut trace);
    }
    assert!(ALLOCATIONS.load(Ordering::Relaxed) > before);
}
