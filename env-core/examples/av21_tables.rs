//! Generates the embedded AV21's g-g-g-v tables (`gg::generate_av21`) and checks them against
//! the bytes in the crate (`env-core/src/gg/av21.ggt`); `--write` writes the file instead
//! (after a change to the generator or the vehicle parameters; the test
//! `gg_tables::the_embedded_av21_tables_are_the_generators_output` says when).
//!
//! ```text
//! cargo run --release -p griprace-env-core --example av21_tables -- --write
//! ```

use std::path::Path;
use std::process::ExitCode;

use griprace_env_core::gg::{AV21_TABLES_PATH, generate_av21};

fn main() -> ExitCode {
    let bytes = match generate_av21() {
        Ok(t) => t.to_le_bytes(),
        Err(e) => {
            eprintln!("av21_tables: generation failed: {e}");
            return ExitCode::FAILURE;
        }
    };
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(AV21_TABLES_PATH);
    match std::env::args().nth(1).as_deref() {
        None => {
            let same = std::fs::read(&path).is_ok_and(|old| old == bytes);
            println!(
                "{AV21_TABLES_PATH}: {}",
                if same {
                    "current"
                } else {
                    "stale (run with --write)"
                }
            );
            if same {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }
        Some("--write") => match griprace_env_core::error::write_file(&path, &bytes) {
            Ok(()) => {
                println!("wrote {} ({} bytes)", path.display(), bytes.len());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("av21_tables: {e}");
                ExitCode::FAILURE
            }
        },
        Some(other) => {
            eprintln!("usage: av21_tables [--write] (unknown argument {other:?})");
            ExitCode::from(2)
        }
    }
}
