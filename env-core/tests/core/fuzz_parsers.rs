//! Every parser of env-core fed mutated and random input: it returns `Ok` or an `Err`, never
//! panics, aborts or allocates by an absurd header (proptest, a few hundred cases per parser, a
//! bounded time in `cargo test`). The regression corpus `tests/fuzz-corpus/` holds the small
//! files that once aborted the process or panicked; each is parsed here and must be refused.

use std::path::PathBuf;

use griprace_env_core::gg::npy;
use griprace_env_core::gripmap::{Grid, GripMap};
use griprace_env_core::track::{builtin, io, procedural};
use proptest::prelude::*;

use crate::common::fuzz::{edits, mutate};

/// The repository's fuzz corpus.
fn corpus() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fuzz-corpus")
}

/// A valid TUM 3D file of the built-in oval (every column, every node).
fn tum_text() -> String {
    let t = builtin::get("lvms_oval").unwrap();
    let n = t.nodes();
    let mut out = String::from(
        "s_m,x_m,y_m,z_m,theta_rad,mu_rad,phi_rad,dtheta_radpm,dmu_radpm,dphi_radpm,\
         w_tr_right_m,w_tr_left_m,omega_x_radpm,omega_y_radpm,omega_z_radpm\n",
    );
    for r in 0..n.len() {
        let row: Vec<String> = n.columns().iter().map(|c| format!("{}", c[r])).collect();
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

fn map_json() -> String {
    let t = builtin::get("lvms_oval").unwrap();
    GripMap::uniform(Grid::for_track(&t, 40, 2, None).unwrap(), 0.9)
        .unwrap()
        .to_json()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn tum_files_never_panic(e in edits()) {
        let _ = io::parse_tum3d(&mutate(&tum_text(), &e), "fuzz.csv", "fuzz");
    }

    #[test]
    fn racetrack_db_files_never_panic(e in edits()) {
        let text = "# x_m,y_m,w_tr_right_m,w_tr_left_m\n0,0,5,5\n100,0,5,5\n100,100,5,5\n\
                    0,100,5,5\n-20,50,5,5\n";
        let _ = io::parse_racetrack_db(&mutate(text, &e), "fuzz.csv", "fuzz");
    }

    #[test]
    fn bounds_files_never_panic(e in edits()) {
        let text = "# x_left,y_left,z_left,x_right,y_right,z_right\n0,5,0,0,-5,0\n100,5,0,100,-5,0\n";
        let _ = io::parse_bounds(&mutate(text, &e), "fuzz.csv", "fuzz");
    }

    #[test]
    fn procedural_tracks_never_panic(e in edits()) {
        let text = builtin::source("road_course").unwrap();
        let _ = procedural::from_toml(&mutate(text, &e), "fuzz.toml");
    }

    #[test]
    fn gripmap_files_never_panic(e in edits()) {
        let _ = GripMap::from_json(&mutate(&map_json(), &e), "fuzz.json");
    }

    #[test]
    fn npy_files_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..256), keep in 0..80usize) {
        let good = npy::encode(&[3, 2], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        let mut b = good[..keep.min(good.len())].to_vec();
        b.extend_from_slice(&bytes);
        let _ = npy::parse(&b, "fuzz.npy");
    }
}

/// The corpus of inputs that once crashed: every file is refused with an error (and none
/// takes long: they are refused before anything is sized by them).
#[test]
fn the_crash_corpus_is_refused() {
    let dir = corpus();
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let t0 = std::time::Instant::now();
        let refused = if name.ends_with(".json") {
            GripMap::load(&path).is_err()
        } else if name.ends_with(".csv") || name.ends_with(".toml") {
            io::load(&path, None).is_err()
        } else {
            continue;
        };
        assert!(refused, "{name} was accepted");
        assert!(
            t0.elapsed().as_secs_f64() < 2.0,
            "{name} took {:?}",
            t0.elapsed()
        );
        seen += 1;
    }
    assert!(seen >= 5, "only {seen} corpus files in {}", dir.display());
}
