//! The planner allocates nothing per cycle once its buffers have grown (a counting global
//! allocator; its own test binary so that nothing else runs beside it).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use griprace_agents::planner::{
    EgoState, GripSource, Opponent, Planner, PlannerConfig, Prediction, RacingLine,
};
use griprace_agents::raceline::{RacelineOptions, speed_profile};
use griprace_env_core::gg::{Edge, GgLookup, GgTables, Limits};
use griprace_env_core::gripmap::{Grid, GripMap};
use griprace_env_core::track::builtin;
use griprace_env_core::vehicle::VehicleParams;

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn no_allocation_per_cycle() {
    let track = builtin::get("lvms_oval").unwrap();
    let l = Limits {
        ax_min: -15.0,
        ax_max: 8.0,
        ay_max: 15.0,
        p: 1.6,
    };
    let tables = GgTables::uniform(15.0, l).unwrap();
    let opts = RacelineOptions {
        v_max: Some(80.0),
        ..RacelineOptions::default()
    };
    let n0 = vec![0.0; (track.length() / opts.ds).ceil() as usize];
    let lk = GgLookup::new(&tables, 0.1, Edge::Clamp).unwrap();
    let line = speed_profile(&track, &lk, None, &VehicleParams::av21(), &n0, &opts).unwrap();
    let gg = GgLookup::new(&tables, 0.0, Edge::Clamp).unwrap();
    let rl = RacingLine::new(&track, &line).unwrap();
    let mut p = Planner::new(&track, rl, gg, 1.93, 4.88, PlannerConfig::default()).unwrap();
    let map = GripMap::uniform(Grid::for_track(&track, 1000, 16, None).unwrap(), 0.9).unwrap();
    let r = p.racing_line().at(500.0);
    let ego = EgoState::from_velocity_frame(&track, 500.0, r.n, r.v, r.chi, 0.0, 0.0);
    let opps = [
        Opponent {
            prediction: Prediction::ConstantSpeed {
                s: 560.0,
                n: 0.0,
                v: 60.0,
            },
            length: 4.88,
            width: 1.93,
        },
        Opponent {
            prediction: Prediction::Raceline {
                s: 620.0,
                n_offset: 1.0,
                speed_scale: 0.8,
            },
            length: 4.88,
            width: 1.93,
        },
    ];
    // Warm-up: both kinds of cycle once.
    p.plan(&ego, &opps, GripSource::Map(&map)).unwrap();
    p.plan(&ego, &opps[..1], GripSource::Uniform(1.0)).unwrap();
    let before = ALLOCS.load(Ordering::Relaxed);
    for k in 0..30 {
        let e = EgoState {
            s: 500.0 + k as f64,
            ..ego
        };
        p.plan(&e, &opps, GripSource::Map(&map)).unwrap();
        p.plan(&e, &opps[..1], GripSource::Uniform(1.0)).unwrap();
    }
    let after = ALLOCS.load(Ordering::Relaxed);
    assert_eq!(
        after - before,
        0,
        "{} allocations in 60 cycles",
        after - before
    );
}
