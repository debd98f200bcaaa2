//! Bridge to `griprace_env_core::gg`: load the g-g-g-v tables, and generate them from vehicle
//! parameters. Tables cross into Python as a dict of numpy arrays.

use std::path::PathBuf;

use griprace_env_core::gg::generate::{GenerateOptions, compare, generate};
use griprace_env_core::gg::{GgTables, Limits};
use griprace_env_core::vehicle::VehicleParams;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays;
use crate::errors::{PyResultExt, guard, interruptible, value_error};

/// The tables as a dict of numpy arrays (`v`, `g`, `alpha`, `rho` [V, g̃, α], `ax_max`,
/// `ax_min`, `ay_max`, `p` [V, g̃]).
fn tables_dict<'py>(py: Python<'py>, t: &GgTables) -> PyResult<Bound<'py, PyDict>> {
    let (nv, ng, na) = (t.v().len(), t.g().len(), t.alpha().len());
    let d = PyDict::new(py);
    d.set_item("v", arrays::array(py, &[nv], t.v().to_vec())?)?;
    d.set_item("g", arrays::array(py, &[ng], t.g().to_vec())?)?;
    d.set_item("alpha", arrays::array(py, &[na], t.alpha().to_vec())?)?;
    let mut rho = Vec::with_capacity(nv * ng * na);
    let mut lim: [Vec<f64>; 4] = Default::default();
    for iv in 0..nv {
        for ig in 0..ng {
            rho.extend((0..na).map(|ia| t.rho_at(iv, ig, ia)));
            let Limits {
                ax_min,
                ax_max,
                ay_max,
                p,
            } = t.limits_at(iv, ig);
            for (k, v) in [ax_max, ax_min, ay_max, p].into_iter().enumerate() {
                lim[k].push(v);
            }
        }
    }
    d.set_item("rho", arrays::array(py, &[nv, ng, na], rho)?)?;
    for (k, name) in ["ax_max", "ax_min", "ay_max", "p"].into_iter().enumerate() {
        d.set_item(
            name,
            arrays::array(py, &[nv, ng], std::mem::take(&mut lim[k]))?,
        )?;
    }
    Ok(d)
}

/// Loads the eight `.npy` tables of `dir`; with `repair`, fixes the known a_x,max outliers and
/// lists every change under the key `repairs`.
#[pyfunction]
#[pyo3(signature = (dir, *, repair = false))]
pub fn load_gg<'py>(py: Python<'py>, dir: PathBuf, repair: bool) -> PyResult<Bound<'py, PyDict>> {
    let mut t = guard("load_gg", || GgTables::load_dir(&dir))?.py()?;
    let repairs: Vec<(usize, usize, String, f64, f64, String)> = if repair {
        t.repair()
            .into_iter()
            .map(|r| (r.iv, r.ig, r.field.to_string(), r.old, r.new, r.reason))
            .collect()
    } else {
        Vec::new()
    };
    let d = tables_dict(py, &t)?;
    d.set_item("repairs", repairs)?;
    Ok(d)
}

/// Generates the velocity-frame g-g-g-v tables from vehicle parameters (a TOML file, or the
/// embedded AV21), on the grid `v` × `g` × `n_alpha` (the shipped grid by default), in parallel.
/// Writes them as `.npy` to `out_dir` when given; compares ρ with the tables in `reference`
/// when given (keys `rms_rel`, `worst_rel`, `worst_cell`). Returns the tables as arrays plus
/// `failed` (rays that did not converge) and `seconds`.
#[pyfunction]
#[pyo3(signature = (*, vehicle = None, out_dir = None, v = None, g = None, n_alpha = 250, theta = 1.0, threads = None, reference = None))]
#[allow(clippy::too_many_arguments)]
pub fn generate_gg<'py>(
    py: Python<'py>,
    vehicle: Option<PathBuf>,
    out_dir: Option<PathBuf>,
    v: Option<Vec<f64>>,
    g: Option<Vec<f64>>,
    n_alpha: usize,
    theta: f64,
    threads: Option<usize>,
    reference: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let params = match &vehicle {
        Some(p) => guard("generate_gg", || VehicleParams::load(p))?.py()?,
        None => VehicleParams::av21(),
    };
    let defaults = GenerateOptions::default();
    if n_alpha > 100_000 {
        return Err(value_error(format!(
            "n_alpha must be ≤ 100000, got {n_alpha}"
        )));
    }
    let opts = GenerateOptions {
        v: v.unwrap_or(defaults.v.clone()),
        g: g.unwrap_or(defaults.g.clone()),
        n_alpha,
        n_half: n_alpha.max(8),
        theta,
        threads,
        ..defaults
    };
    opts.validate().py()?;
    let reference = match reference {
        Some(dir) => Some(guard("generate_gg", || GgTables::load_dir(&dir))?.py()?),
        None => None,
    };
    let (ours, tables, cmp) =
        interruptible(py, "generate_gg", || -> griprace_env_core::Result<_> {
            let ours = generate(&params, &opts)?;
            let tables = ours.to_tables()?;
            let cmp = match &reference {
                Some(r) => {
                    let flat: Vec<f64> = (0..r.v().len())
                        .flat_map(|iv| {
                            (0..r.g().len()).flat_map(move |ig| {
                                (0..r.alpha().len()).map(move |ia| r.rho_at(iv, ig, ia))
                            })
                        })
                        .collect();
                    Some(compare(&ours, &flat)?)
                }
                None => None,
            };
            if let Some(dir) = &out_dir {
                tables.save_npy_dir(dir)?;
            }
            Ok((ours, tables, cmp))
        })?
        .py()?;
    let d = tables_dict(py, &tables)?;
    d.set_item("failed", ours.failed)?;
    d.set_item("seconds", ours.seconds)?;
    if let Some(c) = cmp {
        d.set_item("rms_rel", c.rms_rel)?;
        d.set_item("worst_rel", c.worst_rel)?;
        d.set_item("worst_cell", c.worst_cell)?;
    }
    Ok(d)
}
