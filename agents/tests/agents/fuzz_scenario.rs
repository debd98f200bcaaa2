//! Scenario files fed mutated input: `Scenario::from_toml` (the parser, the validation and
//! every variant's overlay) returns `Ok` or an `Err`, never panics (proptest, 256 cases over the
//! shipped scenario files, edits as in env-core's parser fuzz tests plus TOML punctuation).

use std::path::PathBuf;

use griprace_agents::scenario::{self, Scenario};
use proptest::prelude::*;

use crate::common::fuzz::{mutate, snippet};

/// The shipped scenario files' texts, in name order.
fn shipped() -> Vec<(String, String)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tracks/scenarios");
    scenario::builtin_names()
        .into_iter()
        .map(|n| {
            let text = std::fs::read_to_string(dir.join(format!("{n}.toml"))).unwrap();
            (n.to_string(), text)
        })
        .collect()
}

/// Edits with TOML's own punctuation and keys besides the generic snippets.
fn toml_edits() -> impl Strategy<Value = Vec<(f64, String)>> {
    let piece = prop_oneof![
        snippet(),
        Just("=".to_string()),
        Just("[[run]]\n".to_string()),
        Just("[variant.x]\n".to_string()),
        Just("{".to_string()),
        Just("}".to_string()),
        Just("kind = \"zones\"".to_string()),
        Just("duration = 1e308".to_string()),
        Just("\"\"\"".to_string()),
    ];
    prop::collection::vec((0.0..1.0f64, piece), 1..6)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn scenario_files_never_panic(which in 0..16usize, e in toml_edits()) {
        let files = shipped();
        let (name, text) = &files[which % files.len()];
        let _ = Scenario::from_toml(&mutate(text, &e), &format!("{name} (fuzz)"));
    }
}

/// The unmutated files parse (else the fuzz test above would only test the error paths).
#[test]
fn the_shipped_files_parse_before_mutation() {
    for (name, text) in shipped() {
        Scenario::from_toml(&text, &name).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}
