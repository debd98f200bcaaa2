//! Built-in tracks, embedded in the binary and chosen by name.

use super::Track;
use crate::error::Result;

/// Names of the built-in tracks.
pub fn names() -> Vec<&'static str> {
    todo!()
}

/// The built-in track called `name`.
pub fn get(name: &str) -> Result<Track> {
    let _ = name;
    todo!()
}
