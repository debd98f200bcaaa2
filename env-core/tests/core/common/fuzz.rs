//! Input mutation for the parser fuzz tests (proptest): edits at random places of a valid
//! file, with snippets at the edges of what the parsers read.

use proptest::prelude::*;

/// `text` with `edits` applied: (position fraction, replacement) pairs.
pub fn mutate(text: &str, edits: &[(f64, String)]) -> String {
    let mut s = text.to_string();
    for (at, rep) in edits {
        let mut i = ((s.len() as f64) * at) as usize;
        while i > 0 && !s.is_char_boundary(i) {
            i -= 1;
        }
        let mut j = (i + rep.len().max(1)).min(s.len());
        while j < s.len() && !s.is_char_boundary(j) {
            j += 1;
        }
        s.replace_range(i..j, rep);
    }
    s
}

/// Replacement snippets: numbers at the edges of what f64 and usize hold, separators, junk.
pub fn snippet() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("1e-320".to_string()),
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("0".to_string()),
        Just("-0".to_string()),
        Just("134217728".to_string()),
        Just("18446744073709551615".to_string()),
        Just(",".to_string()),
        Just("\n".to_string()),
        Just("\"".to_string()),
        Just("[".to_string()),
        Just("]".to_string()),
        Just("\u{feff}".to_string()),
        "[ -~]{0,12}",
    ]
}

pub fn edits() -> impl Strategy<Value = Vec<(f64, String)>> {
    prop::collection::vec((0.0..1.0f64, snippet()), 1..6)
}
