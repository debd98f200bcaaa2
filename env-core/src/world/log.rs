//! Trajectory logs: one row per car per step, saved as a columnar `.npz` that numpy reads
//! directly (`numpy.load(path)["speed"]`).
//!
//! The columns, in order, are [`COLUMNS`]: `t` (simulated time [s], f64), `step` (step count,
//! i64), `car` (car index, i64), the [`CarSignals`](crate::vehicle::CarSignals) floats `s, n,
//! chi, speed, ax, ay, ax_tilde, ay_tilde, g_tilde, beta, yaw_rate, theta_true, theta_belief,
//! utilisation_true, utilisation_belief` (f64), the flags `sliding, spun` (bool) and the world
//! position `x, y, z` of the car's `(s, n)` on the ribbon (f64). The `.npz` is a zip archive of
//! uncompressed (stored) entries `<column>.npy`, each a 1-D NPY v1.0 array of all rows.

use std::io::Write;
use std::path::Path;

use super::World;
use crate::error::{Error, Result};

/// The column names, in file and row order (see the [module docs](self)).
pub const COLUMNS: [&str; 23] = [
    "t",
    "step",
    "car",
    "s",
    "n",
    "chi",
    "speed",
    "ax",
    "ay",
    "ax_tilde",
    "ay_tilde",
    "g_tilde",
    "beta",
    "yaw_rate",
    "theta_true",
    "theta_belief",
    "utilisation_true",
    "utilisation_belief",
    "sliding",
    "spun",
    "x",
    "y",
    "z",
];

/// One column of a log, borrowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Column<'a> {
    /// A float column.
    F64(&'a [f64]),
    /// An integer column (`step`, `car`).
    I64(&'a [i64]),
    /// A flag column (`sliding`, `spun`).
    Bool(&'a [bool]),
}

impl Column<'_> {
    /// Number of rows.
    pub fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::I64(v) => v.len(),
            Column::Bool(v) => v.len(),
        }
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Data {
    F64(Vec<f64>),
    I64(Vec<i64>),
    Bool(Vec<bool>),
}

/// A growing trajectory log of a world with a fixed number of cars.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryLog {
    n_cars: usize,
    cols: Vec<Data>,
}

impl TrajectoryLog {
    /// An empty log for worlds of `n_cars` cars.
    pub fn new(n_cars: usize) -> Self {
        let cols = COLUMNS
            .iter()
            .map(|c| match *c {
                "step" | "car" => Data::I64(Vec::new()),
                "sliding" | "spun" => Data::Bool(Vec::new()),
                _ => Data::F64(Vec::new()),
            })
            .collect();
        TrajectoryLog { n_cars, cols }
    }

    /// Number of cars per recorded step.
    pub fn n_cars(&self) -> usize {
        self.n_cars
    }

    /// The column names (= [`COLUMNS`]).
    pub fn columns(&self) -> &'static [&'static str] {
        &COLUMNS
    }

    /// Number of rows (recorded steps × cars).
    pub fn len(&self) -> usize {
        match &self.cols[0] {
            Data::F64(v) => v.len(),
            _ => unreachable!("column t is f64"),
        }
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Drops every row, keeping the buffers.
    pub fn clear(&mut self) {
        for c in &mut self.cols {
            match c {
                Data::F64(v) => v.clear(),
                Data::I64(v) => v.clear(),
                Data::Bool(v) => v.clear(),
            }
        }
    }

    /// The column called `name`, if any.
    pub fn column(&self, name: &str) -> Option<Column<'_>> {
        let i = COLUMNS.iter().position(|c| *c == name)?;
        Some(match &self.cols[i] {
            Data::F64(v) => Column::F64(v),
            Data::I64(v) => Column::I64(v),
            Data::Bool(v) => Column::Bool(v),
        })
    }

    /// The float column called `name` (`None` for unknown and non-float columns).
    pub fn f64_column(&self, name: &str) -> Option<&[f64]> {
        match self.column(name)? {
            Column::F64(v) => Some(v),
            _ => None,
        }
    }

    /// Appends one row per car with the world's current state. Fails, changing nothing, when
    /// the world has another number of cars than the log.
    pub fn record(&mut self, world: &World) -> Result<()> {
        if world.n_cars() != self.n_cars {
            return Err(Error::invalid(format!(
                "trajectory log of {} cars cannot record a world of {} cars",
                self.n_cars,
                world.n_cars()
            )));
        }
        let track = world.track();
        for i in 0..self.n_cars {
            let sig = world.car(i).signals();
            let p = track.to_world(sig.s, sig.n);
            let f = [
                world.time(),
                sig.s,
                sig.n,
                sig.chi,
                sig.speed,
                sig.ax,
                sig.ay,
                sig.ax_tilde,
                sig.ay_tilde,
                sig.g_tilde,
                sig.beta,
                sig.yaw_rate,
                sig.theta_true,
                sig.theta_belief,
                sig.utilisation_true,
                sig.utilisation_belief,
                p[0],
                p[1],
                p[2],
            ];
            let ints = [world.steps() as i64, i as i64];
            let flags = [sig.sliding, sig.spun];
            let (mut fi, mut ii, mut bi) = (0, 0, 0);
            for c in &mut self.cols {
                match c {
                    Data::F64(v) => {
                        v.push(f[fi]);
                        fi += 1;
                    }
                    Data::I64(v) => {
                        v.push(ints[ii]);
                        ii += 1;
                    }
                    Data::Bool(v) => {
                        v.push(flags[bi]);
                        bi += 1;
                    }
                }
            }
        }
        Ok(())
    }

    /// Writes the log to `path` as an uncompressed `.npz` (one `<column>.npy` per column).
    /// Errors name the file.
    pub fn save_npz(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let mut entries = Vec::with_capacity(COLUMNS.len());
        let rows = self.len();
        for (name, c) in COLUMNS.iter().zip(&self.cols) {
            let bytes = match c {
                Data::F64(v) => crate::gg::npy::encode(&[rows], v),
                Data::I64(v) => Ok(npy_bytes(
                    "<i8",
                    rows,
                    v.iter().flat_map(|x| x.to_le_bytes()),
                    8 * rows,
                )),
                Data::Bool(v) => Ok(npy_bytes("|b1", rows, v.iter().map(|b| u8::from(*b)), rows)),
            }
            .map_err(|e| Error::invalid(format!("{}: {e}", path.display())))?;
            entries.push((format!("{name}.npy"), bytes));
        }
        crate::error::write_atomic(path, |w| write_zip(w, &entries))
    }
}

/// A 1-D NPY v1.0 file of `rows` items of dtype `descr`, payload `data` (`n_bytes` bytes).
fn npy_bytes(descr: &str, rows: usize, data: impl Iterator<Item = u8>, n_bytes: usize) -> Vec<u8> {
    let mut header =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({rows},), }}");
    let total = 10 + header.len() + 1;
    header.extend(std::iter::repeat_n(' ', total.div_ceil(64) * 64 - total));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + n_bytes);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend(data);
    out
}

const fn crc_table() -> [u32; 256] {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
}

static CRC_TABLE: [u32; 256] = crc_table();

/// CRC-32 (IEEE, as zip uses it) of `data`.
pub fn crc32(data: &[u8]) -> u32 {
    let mut c = !0u32;
    for b in data {
        c = CRC_TABLE[((c ^ u32::from(*b)) & 0xFF) as usize] ^ (c >> 8);
    }
    !c
}

fn too_big() -> std::io::Error {
    std::io::Error::other("npz larger than 4 GiB (zip64 is not supported)")
}

/// Writes a zip archive of stored (uncompressed) `entries` (name, bytes).
fn write_zip(w: &mut dyn Write, entries: &[(String, Vec<u8>)]) -> std::io::Result<()> {
    // DOS date 1980-01-01 00:00.
    const DATE: u16 = 0x0021;
    let mut offset: u64 = 0;
    let mut central = Vec::new();
    for (name, data) in entries {
        let crc = crc32(data);
        let size = u32::try_from(data.len()).map_err(|_| too_big())?;
        let local_off = u32::try_from(offset).map_err(|_| too_big())?;
        let nm = name.as_bytes();
        let mut h = Vec::with_capacity(30 + nm.len());
        h.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        h.extend_from_slice(&20u16.to_le_bytes()); // version needed
        h.extend_from_slice(&0u16.to_le_bytes()); // flags
        h.extend_from_slice(&0u16.to_le_bytes()); // method: stored
        h.extend_from_slice(&0u16.to_le_bytes()); // time
        h.extend_from_slice(&DATE.to_le_bytes());
        h.extend_from_slice(&crc.to_le_bytes());
        h.extend_from_slice(&size.to_le_bytes());
        h.extend_from_slice(&size.to_le_bytes());
        h.extend_from_slice(&(nm.len() as u16).to_le_bytes());
        h.extend_from_slice(&0u16.to_le_bytes()); // extra length
        h.extend_from_slice(nm);
        w.write_all(&h)?;
        w.write_all(data)?;
        offset += (h.len() + data.len()) as u64;

        central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        central.extend_from_slice(&20u16.to_le_bytes()); // version made by
        central.extend_from_slice(&20u16.to_le_bytes()); // version needed
        central.extend_from_slice(&0u16.to_le_bytes()); // flags
        central.extend_from_slice(&0u16.to_le_bytes()); // method
        central.extend_from_slice(&0u16.to_le_bytes()); // time
        central.extend_from_slice(&DATE.to_le_bytes());
        central.extend_from_slice(&crc.to_le_bytes());
        central.extend_from_slice(&size.to_le_bytes());
        central.extend_from_slice(&size.to_le_bytes());
        central.extend_from_slice(&(nm.len() as u16).to_le_bytes());
        central.extend_from_slice(&[0; 8]); // extra, comment, disk, internal attr (2 each)
        central.extend_from_slice(&0u32.to_le_bytes()); // external attributes
        central.extend_from_slice(&local_off.to_le_bytes());
        central.extend_from_slice(nm);
    }
    let cd_off = u32::try_from(offset).map_err(|_| too_big())?;
    let cd_len = u32::try_from(central.len()).map_err(|_| too_big())?;
    w.write_all(&central)?;
    let n = entries.len() as u16;
    let mut e = Vec::with_capacity(22);
    e.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    e.extend_from_slice(&[0; 4]); // disk numbers
    e.extend_from_slice(&n.to_le_bytes());
    e.extend_from_slice(&n.to_le_bytes());
    e.extend_from_slice(&cd_len.to_le_bytes());
    e.extend_from_slice(&cd_off.to_le_bytes());
    e.extend_from_slice(&0u16.to_le_bytes()); // comment length
    w.write_all(&e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }
}
