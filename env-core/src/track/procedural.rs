//! Procedural tracks from a small declarative TOML file of straights and arcs.

use super::Track;
use crate::error::Result;

/// Builds a track from the TOML text of a procedural track file; `path` names it in errors.
pub fn from_toml(text: &str, path: &str) -> Result<Track> {
    let _ = (text, path);
    todo!()
}
