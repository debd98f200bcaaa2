//! GripMap recipes as configuration: a serde enum tagged by `kind` (`uniform`, `plateau`,
//! `random_field`, `file`), each kind with exactly its own keys (unknown keys are rejected and
//! the message lists the kind's keys), built on a track with [`MapSpec::build`].
//!
//! ```
//! use griprace_env_core::gripmap::{RefLine, spec::MapSpec};
//! use griprace_env_core::track::builtin;
//!
//! let spec: MapSpec = toml::from_str("kind = \"plateau\"\npeak = 1.0\nfloor = 0.7").unwrap();
//! let track = builtin::get("ring").unwrap();
//! let map = spec.build(&track, &RefLine::constant(0.0), "truth").unwrap();
//! assert!((map.lookup(10.0, 0.0) - 1.0).abs() < 1e-12);
//! let bad = toml::from_str::<MapSpec>("kind = \"uniform\"\npeak = 1.0").unwrap_err();
//! assert!(bad.to_string().contains("unknown field `peak`"));
//! ```

use std::path::Path;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::{Grid, GripMap, Plateau, RandomField, RefLine, Zone};
use crate::error::{Error, Result};
use crate::track::Track;

fn one() -> f64 {
    1.0
}
fn two() -> f64 {
    2.0
}
fn quarter() -> f64 {
    0.25
}
fn plateau_floor() -> f64 {
    0.65
}
fn three() -> f64 {
    3.0
}
fn four() -> f64 {
    4.0
}
fn field_mean() -> f64 {
    0.875
}
fn field_std() -> f64 {
    0.1
}
fn field_corr() -> f64 {
    150.0
}
fn field_seed() -> u64 {
    7
}
fn field_clip() -> (f64, f64) {
    (0.75, 1.0)
}

/// A GripMap recipe; see the [module docs](self).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum MapSpec {
    /// θ the same everywhere.
    Uniform(UniformSpec),
    /// θ `peak` in a band around a reference line, falling to `floor` away from it.
    Plateau(PlateauSpec),
    /// A smooth Gaussian random field of θ.
    RandomField(RandomFieldSpec),
    /// A map file written by `GripMap::save`.
    File(FileSpec),
}

/// `kind = "uniform"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct UniformSpec {
    /// θ everywhere (1).
    #[serde(default = "one")]
    pub theta: f64,
    /// Zones painted over the map.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub zones: Vec<ZoneSpec>,
    /// Cell length along s [m] (2).
    #[serde(default = "two")]
    pub cell_s: f64,
    /// Cell width across [m] (0.25).
    #[serde(default = "quarter")]
    pub cell_n: f64,
}

/// `kind = "plateau"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlateauSpec {
    /// θ on the reference line (1).
    #[serde(default = "one")]
    pub peak: f64,
    /// θ far from it (0.65).
    #[serde(default = "plateau_floor")]
    pub floor: f64,
    /// Half width of the full-grip band [m] (3).
    #[serde(default = "three")]
    pub half_width: f64,
    /// Width of the transition to the floor [m] (4).
    #[serde(default = "four")]
    pub falloff: f64,
    /// Lateral offset of the plateau's centre from the line the map is built around [m] (0;
    /// e.g. a plateau over the low line and the inside of an oval).
    #[serde(default)]
    pub center: f64,
    /// Zones painted over the map.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub zones: Vec<ZoneSpec>,
    /// Cell length along s [m] (2).
    #[serde(default = "two")]
    pub cell_s: f64,
    /// Cell width across [m] (0.25).
    #[serde(default = "quarter")]
    pub cell_n: f64,
}

/// `kind = "random_field"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RandomFieldSpec {
    /// Mean θ (0.875).
    #[serde(default = "field_mean")]
    pub mean: f64,
    /// Standard deviation (0.1).
    #[serde(default = "field_std")]
    pub std: f64,
    /// Correlation length [m] (150).
    #[serde(default = "field_corr")]
    pub corr_length: f64,
    /// Seed (7).
    #[serde(default = "field_seed")]
    pub seed: u64,
    /// Clip range ([0.75, 1.0]).
    #[serde(default = "field_clip")]
    pub clip: (f64, f64),
    /// Zones painted over the map.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub zones: Vec<ZoneSpec>,
    /// Cell length along s [m] (2).
    #[serde(default = "two")]
    pub cell_s: f64,
    /// Cell width across [m] (0.25).
    #[serde(default = "quarter")]
    pub cell_n: f64,
}

/// `kind = "file"`: the map's own grid is kept.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FileSpec {
    /// A GripMap file written by `GripMap::save`.
    pub path: String,
}

/// A rectangular zone of constant θ (see [`Zone`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ZoneSpec {
    /// Start along s [m].
    pub s_start: f64,
    /// End along s [m] (smaller than the start: wraps over the seam).
    pub s_end: f64,
    /// Lower lateral bound [m].
    pub n_min: f64,
    /// Upper lateral bound [m].
    pub n_max: f64,
    /// θ inside.
    pub value: f64,
    /// Soft edge [m] (default 0).
    #[serde(default)]
    pub soft: f64,
}

impl MapSpec {
    /// A uniform θ on cells of `cell_s` × `cell_n` m.
    pub fn uniform(theta: f64, cell_s: f64, cell_n: f64) -> MapSpec {
        MapSpec::Uniform(UniformSpec {
            theta,
            zones: Vec::new(),
            cell_s,
            cell_n,
        })
    }

    /// The default ground truth: grippy along the racing line, dusty outside.
    pub fn plateau_default() -> MapSpec {
        MapSpec::Plateau(PlateauSpec {
            peak: 1.0,
            floor: 0.65,
            half_width: 3.0,
            falloff: 4.0,
            center: 0.0,
            zones: Vec::new(),
            cell_s: 2.0,
            cell_n: 0.25,
        })
    }

    /// The kind's name as written in files.
    pub fn kind(&self) -> &'static str {
        match self {
            MapSpec::Uniform(_) => "uniform",
            MapSpec::Plateau(_) => "plateau",
            MapSpec::RandomField(_) => "random_field",
            MapSpec::File(_) => "file",
        }
    }

    /// The cell size `(cell_s, cell_n)` [m] (a file's: none, the file's grid is kept).
    pub fn cells(&self) -> Option<(f64, f64)> {
        match self {
            MapSpec::Uniform(u) => Some((u.cell_s, u.cell_n)),
            MapSpec::Plateau(p) => Some((p.cell_s, p.cell_n)),
            MapSpec::RandomField(r) => Some((r.cell_s, r.cell_n)),
            MapSpec::File(_) => None,
        }
    }

    /// The same recipe with the random field's seed replaced by `seed`; `None` for the other
    /// kinds (their maps have no seed).
    pub fn with_seed(&self, seed: u64) -> Option<MapSpec> {
        match self {
            MapSpec::RandomField(r) => {
                let mut r = r.clone();
                r.seed = seed;
                Some(MapSpec::RandomField(r))
            }
            _ => None,
        }
    }

    /// The zones painted over the map.
    pub fn zones(&self) -> &[ZoneSpec] {
        match self {
            MapSpec::Uniform(u) => &u.zones,
            MapSpec::Plateau(p) => &p.zones,
            MapSpec::RandomField(r) => &r.zones,
            MapSpec::File(_) => &[],
        }
    }

    /// Builds the map on `track` around the racing line `n_ref`; `what` names it in errors.
    pub fn build(&self, track: &Track, n_ref: &RefLine, what: &str) -> Result<GripMap> {
        let grid = |cell_s: f64, cell_n: f64| -> Result<Grid> {
            for (key, v) in [("cell_s", cell_s), ("cell_n", cell_n)] {
                if !(v.is_finite() && v > 0.0 && v <= 100.0) {
                    return Err(Error::invalid(format!(
                        "{what}.{key} = {v} must lie in (0, 100] m"
                    )));
                }
            }
            let s_dim = ((track.length() / cell_s).round() as usize).max(1);
            let n_dim = ((track.max_half_width() / cell_n).ceil() as usize).max(1);
            Grid::for_track(track, s_dim, n_dim, None)
        };
        let map = match self {
            MapSpec::File(f) => {
                let m = GripMap::load(Path::new(&f.path))?;
                m.check_track(track)?;
                return Ok(m);
            }
            MapSpec::Uniform(u) => GripMap::uniform(grid(u.cell_s, u.cell_n)?, u.theta)?,
            MapSpec::Plateau(p) => {
                let pl = Plateau {
                    peak: p.peak,
                    floor: p.floor,
                    half_width: p.half_width,
                    falloff: p.falloff,
                };
                if !(p.center.is_finite() && p.center.abs() <= 100.0) {
                    return Err(Error::invalid(format!(
                        "{what}.center = {} must lie in [-100, 100] m",
                        p.center
                    )));
                }
                GripMap::plateau(grid(p.cell_s, p.cell_n)?, &n_ref.shifted(p.center), &pl)?
            }
            MapSpec::RandomField(r) => {
                let rf = RandomField {
                    seed: r.seed,
                    corr_length: r.corr_length,
                    mean: r.mean,
                    std: r.std,
                    min: r.clip.0,
                    max: r.clip.1,
                };
                GripMap::random_field(grid(r.cell_s, r.cell_n)?, &rf)?
            }
        };
        if self.zones().is_empty() {
            return Ok(map);
        }
        let zones: Vec<Zone> = self
            .zones()
            .iter()
            .map(|z| Zone {
                s_start: z.s_start,
                s_end: z.s_end,
                n_min: z.n_min,
                n_max: z.n_max,
                value: z.value,
                soft: z.soft,
            })
            .collect();
        map.with_zones(&zones)
    }
}
