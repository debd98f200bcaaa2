//! Built-in tracks, embedded in the binary and chosen by name.
//!
//! The tracks are the procedural TOML files of the repository's `tracks/` folder (see
//! [`super::procedural`]), embedded at compile time and built on first use; later requests
//! return a copy of the cached track.

use std::sync::OnceLock;

use super::Track;
use super::procedural;
use crate::error::{Error, Result};

/// The embedded sources: (name, TOML text).
const SOURCES: [(&str, &str); 3] = [
    ("lvms_oval", include_str!("../../../tracks/lvms_oval.toml")),
    (
        "road_course",
        include_str!("../../../tracks/road_course.toml"),
    ),
    ("ring", include_str!("../../../tracks/ring.toml")),
];

static CACHE: [OnceLock<Track>; SOURCES.len()] = [const { OnceLock::new() }; SOURCES.len()];

/// Names of the built-in tracks.
pub fn names() -> Vec<&'static str> {
    SOURCES.iter().map(|(n, _)| *n).collect()
}

/// The TOML source of the built-in track called `name`.
pub fn source(name: &str) -> Result<&'static str> {
    index(name).map(|i| SOURCES[i].1)
}

fn index(name: &str) -> Result<usize> {
    SOURCES.iter().position(|(n, _)| *n == name).ok_or_else(|| {
        Error::invalid(format!(
            "unknown built-in track {name:?}; available: {}",
            names().join(", ")
        ))
    })
}

/// The built-in track called `name`.
pub fn get(name: &str) -> Result<Track> {
    let i = index(name)?;
    if let Some(t) = CACHE[i].get() {
        return Ok(t.clone());
    }
    let (n, text) = SOURCES[i];
    let track = procedural::from_toml(text, &format!("builtin:{n}"))?;
    Ok(CACHE[i].get_or_init(|| track).clone())
}
