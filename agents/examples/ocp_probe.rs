//! Diagnostic runs of the raceline OCP: `cargo run --release -p griprace-agents --example
//! ocp_probe -- CASE [print_level]` with CASE one of `lvms`, `ring_zone`, `yas`, `yas_map`.

use std::path::PathBuf;

use griprace_agents::raceline::RacelineOptions;
use griprace_agents::raceline::ocp::optimize_with_report;
use griprace_env_core::gg::GgTables;
use griprace_env_core::gripmap::{Grid, GripMap, Zone};
use griprace_env_core::track::{builtin, io};
use griprace_env_core::vehicle::VehicleParams;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = args.get(1).map(String::as_str).unwrap_or("lvms");
    let pl: i32 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(0);
    let data = std::env::var_os("GRIPRACE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    let t = if std::env::var_os("UNIFORM_GG").is_some() {
        let l = griprace_env_core::gg::Limits {
            ax_min: -16.0,
            ax_max: 8.0,
            ay_max: 16.0,
            p: 1.5,
        };
        GgTables::uniform(16.0, l).unwrap()
    } else {
        GgTables::load_dir(&data.join("gg/dallaraAV21")).unwrap()
    };
    let p = VehicleParams::av21();
    let mut o = RacelineOptions {
        print_level: pl,
        solver_options: std::env::var("OCP_OPTS")
            .unwrap_or_default()
            .split(',')
            .filter_map(|kv| kv.split_once('='))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        ..RacelineOptions::default()
    };
    let (track, map) = match case {
        "lvms" => (
            io::load(&data.join("tum3d/lvms_3d_smoothed.csv"), None).unwrap(),
            None,
        ),
        "ring_zone" => {
            o.ds = 5.0;
            let track = builtin::get("ring").unwrap();
            let grid = Grid::new(track.length(), 400, 16, 8.0).unwrap();
            let m = GripMap::uniform(grid, 1.0)
                .unwrap()
                .with_zones(&[Zone {
                    s_start: 100.0,
                    s_end: 250.0,
                    n_min: -8.0,
                    n_max: 0.0,
                    value: 0.6,
                    soft: 5.0,
                }])
                .unwrap();
            (track, Some(m))
        }
        "yas" | "yas_map" => {
            let track = io::load(&data.join("racetrack_database/YasMarina.csv"), None).unwrap();
            let (uniform, map) = griprace_agents::raceline::yas_marina_maps(&track).unwrap();
            (track, Some(if case == "yas" { uniform } else { map }))
        }
        f if f.ends_with(".csv") => {
            let track = io::load(std::path::Path::new(f), None).unwrap();
            let th: f64 = std::env::var("THETA")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(1.0);
            let grid = Grid::new(track.length(), 2000, 10, 10.0).unwrap();
            (track, Some(GripMap::uniform(grid, th).unwrap()))
        }
        other => panic!("unknown case {other}"),
    };
    let r = optimize_with_report(&track, &t, map.as_ref(), &p, &o);
    match r {
        Ok((r, rep)) => println!(
            "{case}: lap {:.4} s, {} it, {:.2} s, status {}, viol {:.2e}, start viol {:.2e}",
            r.lap_time,
            r.iterations,
            r.solve_time_s,
            rep.status,
            r.max_violation,
            rep.start_violation
        ),
        Err(e) => println!("{case}: {e}"),
    }
}
