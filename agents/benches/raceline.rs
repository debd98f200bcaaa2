//! Solve-time benchmark of the minimum-lap-time OCP (one core): Las Vegas (2 m, reference
//! lap times 27.1166 s / 27.1155 s, reference solve 16 s in Ipopt) and Yas Marina (2 m,
//! flat). Run: `cargo bench -p griprace-agents --bench raceline`.

#[path = "../../env-core/tests/common/mod.rs"]
mod common;

use griprace_agents::raceline::RacelineOptions;
use griprace_agents::raceline::ocp::optimize_with_report;
use griprace_env_core::gg::GgTables;
use griprace_env_core::track::io;
use griprace_env_core::vehicle::VehicleParams;

fn main() {
    let Some(dir) = common::data_dir() else {
        return;
    };
    let tables = GgTables::load_dir(&dir.join("gg/dallaraAV21")).expect("gg tables");
    let p = VehicleParams::av21();
    let opts = RacelineOptions::default();
    let cases = [
        ("tum3d/lvms_3d_smoothed.csv", Some(27.1166)),
        ("tum3d/lvms_3d_rl_as_ref_smoothed.csv", Some(27.1155)),
        ("racetrack_database/YasMarina.csv", None),
    ];
    for (file, reference) in cases {
        let track = io::load(&dir.join(file), None).expect("track");
        match optimize_with_report(&track, &tables, None, &p, &opts) {
            Ok((r, rep)) => {
                let cmp = reference
                    .map(|t| {
                        format!(
                            ", ref {t:.4} s ({:+.3} %), {:.1}× faster than the reference's 16 s",
                            100.0 * (r.lap_time / t - 1.0),
                            16.0 / r.solve_time_s
                        )
                    })
                    .unwrap_or_default();
                println!(
                    "{file}: N = {}, lap {:.4} s{cmp}; {} it, {:.2} s, status {}, dual inf {:.1e}, max viol {:.1e}",
                    rep.nodes,
                    r.lap_time,
                    r.iterations,
                    r.solve_time_s,
                    rep.status,
                    rep.dual_inf,
                    r.max_violation
                );
            }
            Err(e) => println!("{file}: FAILED: {e}"),
        }
    }
}
