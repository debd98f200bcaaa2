//! GripMap files: self-describing JSON that round-trips bit-exactly.
//!
//! ```json
//! {
//!   "format": "griprace.gripmap",
//!   "version": 1,
//!   "track": "lvms_oval",
//!   "s_max": 2414.0,
//!   "s_dim": 2414,
//!   "n_dim": 12,
//!   "w_max": 12.0,
//!   "channels": ["theta"],
//!   "theta": [
//!     [1.0, 1.0, ...],
//!     ...
//!   ]
//! }
//! ```
//!
//! `theta` is either a list of `n_channels · s_dim` rows of `N = 2·n_dim` numbers (row
//! `c·s_dim + i` holds channel `c`, cell row `i`) — what [`GripMap::to_json`] writes — or one
//! flat list of `n_channels · s_dim · N` numbers in the same order. Numbers are written in the
//! shortest form that parses back to the same `f64`. Loading checks the format tag, the version,
//! unknown or missing fields, the grid, the shape of `theta` and every value (finite, in
//! `[THETA_MIN, THETA_MAX]`); errors name the file and the field (and the line and column for
//! JSON syntax errors).

use std::fmt::Write as _;
use std::path::Path;

use serde::Deserialize;
use serde_json::Value;

use super::{Grid, GripMap};
use crate::error::{Error, Result};

/// The value of the `"format"` field.
pub const FORMAT: &str = "griprace.gripmap";
/// The file version written and read by this build.
pub const VERSION: u64 = 1;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileIn {
    format: String,
    version: u64,
    #[serde(default)]
    track: String,
    s_max: f64,
    s_dim: usize,
    n_dim: usize,
    w_max: f64,
    channels: Vec<String>,
    theta: Value,
}

fn json<T: serde::Serialize + ?Sized>(v: &T) -> String {
    // Serialising plain strings, numbers and slices of f64 cannot fail.
    serde_json::to_string(v).unwrap_or_default()
}

fn number(v: &Value, what: impl FnOnce() -> String) -> Result<f64> {
    match v {
        Value::Number(x) => x
            .as_f64()
            .ok_or_else(|| Error::invalid(format!("{}: {x} is not representable as f64", what()))),
        other => Err(Error::invalid(format!(
            "{}: expected a number, found {}",
            what(),
            kind(other)
        ))),
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

fn theta_values(v: &Value, rows: usize, n_lat: usize) -> Result<Vec<f64>> {
    let Value::Array(items) = v else {
        return Err(Error::invalid(format!(
            "field theta: expected a list of rows or a flat list of numbers, found {}",
            kind(v)
        )));
    };
    let total = rows * n_lat;
    // Reserve what the file holds, not what its header claims (checked against it below).
    let mut out = Vec::with_capacity(total.min(items.len().saturating_mul(n_lat)));
    if items.first().is_some_and(Value::is_array) {
        if items.len() != rows {
            return Err(Error::invalid(format!(
                "field theta: found {} rows, expected channels·s_dim = {rows}",
                items.len()
            )));
        }
        for (i, row) in items.iter().enumerate() {
            let Value::Array(row) = row else {
                return Err(Error::invalid(format!(
                    "field theta[{i}]: expected a row (list) of {n_lat} numbers, found {}",
                    kind(row)
                )));
            };
            if row.len() != n_lat {
                return Err(Error::invalid(format!(
                    "field theta[{i}]: row has {} values, expected N = 2·n_dim = {n_lat}",
                    row.len()
                )));
            }
            for (j, x) in row.iter().enumerate() {
                out.push(number(x, || format!("field theta[{i}][{j}]"))?);
            }
        }
    } else {
        if items.len() != total {
            return Err(Error::invalid(format!(
                "field theta: flat list has {} values, expected channels·s_dim·N = {total}",
                items.len()
            )));
        }
        for (k, x) in items.iter().enumerate() {
            out.push(number(x, || format!("field theta[{k}]"))?);
        }
    }
    Ok(out)
}

/// Re-labels an argument error as a problem of the file `path`.
fn in_file(path: &str, e: Error) -> Error {
    match e {
        Error::Invalid(msg) => Error::parse(path, 0, msg),
        other => other,
    }
}

impl GripMap {
    /// The map as self-describing JSON (one line per row of θ), see [`io`](self).
    pub fn to_json(&self) -> String {
        let g = &self.grid;
        let mut out = String::with_capacity(64 + self.theta.len() * 20);
        // Writing into a String cannot fail.
        let _ = write!(
            out,
            "{{\n  \"format\": {},\n  \"version\": {VERSION},\n  \"track\": {},\n  \"s_max\": {},\n  \"s_dim\": {},\n  \"n_dim\": {},\n  \"w_max\": {},\n  \"channels\": {},\n  \"theta\": [",
            json(FORMAT),
            json(&self.track_name),
            json(&g.s_max),
            g.s_dim,
            g.n_dim,
            json(&g.w_max),
            json(&self.channels),
        );
        for (k, row) in self.theta.chunks(g.n_lat()).enumerate() {
            out.push_str(if k == 0 { "\n    " } else { ",\n    " });
            out.push_str(&json(row));
        }
        out.push_str("\n  ]\n}\n");
        out
    }

    /// Parses a map from JSON text; `path` names the source in errors.
    pub fn from_json(text: &str, path: &str) -> Result<Self> {
        let f: FileIn = serde_json::from_str(text).map_err(|e| {
            let msg = if e.line() > 0 {
                format!("{e}")
            } else {
                format!("invalid GripMap JSON: {e}")
            };
            Error::parse(path, e.line(), msg)
        })?;
        if f.format != FORMAT {
            return Err(Error::parse(
                path,
                0,
                format!("field format: expected {FORMAT:?}, found {:?}", f.format),
            ));
        }
        if f.version != VERSION {
            return Err(Error::parse(
                path,
                0,
                format!(
                    "field version: unsupported version {} (this build reads version {VERSION})",
                    f.version
                ),
            ));
        }
        let grid = Grid::new(f.s_max, f.s_dim, f.n_dim, f.w_max)
            .map_err(|e| in_file(path, Error::invalid(format!("grid fields: {e}"))))?;
        let rows = f.channels.len() * grid.s_dim;
        let theta = theta_values(&f.theta, rows, grid.n_lat()).map_err(|e| in_file(path, e))?;
        let mut gm = GripMap::from_array(grid, f.channels, theta)
            .map_err(|e| in_file(path, Error::invalid(format!("field theta/channels: {e}"))))?;
        gm.track_name = f.track;
        Ok(gm)
    }

    /// Writes [`GripMap::to_json`] to `path`.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::error::write_file(path, self.to_json().as_bytes())
    }

    /// Reads a map written by [`GripMap::save`] (or by hand), validating everything.
    pub fn load(path: &Path) -> Result<Self> {
        let text = crate::error::read_to_string(path)?;
        GripMap::from_json(&text, &path.display().to_string())
    }
}
