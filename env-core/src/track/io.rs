//! Track file formats: TUM 3D track data, TUM 3D boundary pairs, racetrack-database 2D centre
//! lines and our own procedural TOML.

use std::path::Path;

use super::Track;
use crate::error::{Error, Result};

/// The track file formats GripRace reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackFormat {
    /// TUM 3D track data: 15 columns `s_m, x_m, …, omega_z_radpm` (`tum-methods.md` §1.1).
    Tum3d,
    /// TUM 3D boundary pairs: `right_bound_x, …, left_bound_z`.
    TumBounds,
    /// racetrack-database 2D centre line: `x_m, y_m, w_tr_right_m, w_tr_left_m`.
    RacetrackDb,
    /// GripRace procedural track (TOML segments, see `tracks/`).
    Procedural,
}

impl TrackFormat {
    /// Parses a format name: `tum3d`, `tum_bounds`, `racetrack_db`, `procedural`.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "tum3d" => Ok(TrackFormat::Tum3d),
            "tum_bounds" => Ok(TrackFormat::TumBounds),
            "racetrack_db" => Ok(TrackFormat::RacetrackDb),
            "procedural" => Ok(TrackFormat::Procedural),
            other => Err(Error::invalid(format!(
                "unknown track format {other:?}; expected one of tum3d, tum_bounds, racetrack_db, procedural"
            ))),
        }
    }
}

/// Loads a track file, detecting the format from its extension and header unless given.
pub fn load(path: &Path, format: Option<TrackFormat>) -> Result<Track> {
    let _ = (path, format);
    todo!("track io")
}
