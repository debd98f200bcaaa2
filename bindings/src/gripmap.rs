//! `griprace._core.GripMap` and the module function `render_png`.

use std::path::PathBuf;
use std::sync::Arc;

use griprace_env_core::gripmap::{Grid, GripMap, Plateau, RandomField, RefLine, Zone};
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::arrays;
use crate::errors::{PyResultExt, guard, value_error};
use crate::track::PyTrack;

/// A dense Frenet grid of grip scaling factors θ.
#[pyclass(name = "GripMap", module = "griprace._core", frozen)]
pub struct PyGripMap {
    /// The core map.
    pub inner: Arc<GripMap>,
}

fn wrap(mut gm: GripMap, track: Option<&PyTrack>) -> PyGripMap {
    if let Some(t) = track
        && gm.track_name().is_empty()
    {
        gm.set_track_name(t.inner.name());
    }
    PyGripMap {
        inner: Arc::new(gm),
    }
}

fn grid_for(track: &PyTrack, s_dim: usize, n_dim: usize, w_max: Option<f64>) -> PyResult<Grid> {
    guard("Grid.for_track", || {
        Grid::for_track(&track.inner, s_dim, n_dim, w_max)
    })?
    .py()
}

fn default_channels(c: usize) -> Vec<String> {
    if c == 1 {
        vec!["theta".to_string()]
    } else {
        (0..c).map(|k| format!("theta_{k}")).collect()
    }
}

/// Reads a float64 array of shape (s_dim, n_lat) or (C, s_dim, n_lat) into (C, s_dim, n_lat, values).
fn theta_cube(theta: &Bound<'_, PyAny>) -> PyResult<(usize, usize, usize, Vec<f64>)> {
    let a = arrays::as_f64_array(theta)?;
    let shape = a.shape().to_vec();
    let expected = "expected theta of shape (s_dim, 2*n_dim) or (C, s_dim, 2*n_dim)";
    let (c, s, n) = match shape.as_slice() {
        [s, n] => (1, *s, *n),
        [c, s, n] => (*c, *s, *n),
        _ => return Err(value_error(format!("{expected}, got shape {shape:?}"))),
    };
    if c == 0 || s == 0 || n == 0 || n % 2 != 0 {
        return Err(value_error(format!(
            "{expected} with C, s_dim ≥ 1 and an even, non-zero last axis, got shape {shape:?}"
        )));
    }
    let ro = a.readonly();
    let view = ro.as_array();
    let v = match view.as_slice() {
        Some(s) => s.to_vec(),
        None => view.iter().copied().collect(),
    };
    Ok((c, s, n, v))
}

fn check_cube_shape(got: &[usize], grid: &Grid) -> PyResult<()> {
    let want = [grid.s_dim, grid.n_lat()];
    if got != want {
        return Err(value_error(format!(
            "fn must return an array of shape ({}, {}) = (s_dim, 2*n_dim), got shape {got:?}",
            want[0], want[1]
        )));
    }
    Ok(())
}

const ZONE_KEYS: [&str; 6] = ["s_start", "s_end", "n_min", "n_max", "value", "soft"];

fn zone_from_dict(k: usize, item: &Bound<'_, PyAny>) -> PyResult<Zone> {
    let d = item
        .cast::<PyDict>()
        .map_err(|_| value_error(format!("zone {k}: expected a dict with keys {ZONE_KEYS:?}")))?;
    for key in d.keys() {
        let key: String = key.extract()?;
        if !ZONE_KEYS.contains(&key.as_str()) {
            return Err(value_error(format!(
                "zone {k}: unknown key {key:?}; expected exactly {ZONE_KEYS:?}"
            )));
        }
    }
    let get = |name: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(name)?.ok_or_else(|| {
            value_error(format!(
                "zone {k}: missing key {name:?}; expected {ZONE_KEYS:?}"
            ))
        })
    };
    let num = |name: &str| -> PyResult<f64> {
        get(name)?
            .extract::<f64>()
            .map_err(|_| value_error(format!("zone {k}: {name} must be a number")))
    };
    Ok(Zone {
        s_start: num("s_start")?,
        s_end: num("s_end")?,
        n_min: num("n_min")?,
        n_max: num("n_max")?,
        value: num("value")?,
        soft: num("soft")?,
    })
}

#[pymethods]
impl PyGripMap {
    /// θ ≡ `theta` on a grid of `s_dim` × `2*n_dim` cells covering the track.
    #[staticmethod]
    #[pyo3(signature = (track, s_dim, n_dim, theta=1.0, w_max=None))]
    fn uniform(
        track: &PyTrack,
        s_dim: usize,
        n_dim: usize,
        theta: f64,
        w_max: Option<f64>,
    ) -> PyResult<Self> {
        let grid = grid_for(track, s_dim, n_dim, w_max)?;
        let gm = guard("GripMap.uniform", || GripMap::uniform(grid, theta))?.py()?;
        Ok(wrap(gm, Some(track)))
    }

    /// A map from an array of θ: shape (s_dim, 2*n_dim) or (C, s_dim, 2*n_dim).
    #[staticmethod]
    #[pyo3(signature = (track, theta, w_max=None, channels=None))]
    fn from_array(
        track: &PyTrack,
        theta: &Bound<'_, PyAny>,
        w_max: Option<f64>,
        channels: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let (c, s_dim, n_lat, values) = theta_cube(theta)?;
        let channels = match channels {
            Some(ch) if ch.len() != c => {
                return Err(value_error(format!(
                    "channels has {} names but theta has {c} channel(s)",
                    ch.len()
                )));
            }
            Some(ch) => ch,
            None => default_channels(c),
        };
        let grid = grid_for(track, s_dim, n_lat / 2, w_max)?;
        let gm = guard("GripMap.from_array", || {
            GripMap::from_array(grid, channels, values)
        })?
        .py()?;
        Ok(wrap(gm, Some(track)))
    }

    /// A map from `fn(s, n)`, called once with the cell-centre arrays of shape (s_dim, 2*n_dim).
    #[staticmethod]
    #[pyo3(signature = (track, s_dim, n_dim, r#fn, w_max=None))]
    fn from_function(
        py: Python<'_>,
        track: &PyTrack,
        s_dim: usize,
        n_dim: usize,
        r#fn: &Bound<'_, PyAny>,
        w_max: Option<f64>,
    ) -> PyResult<Self> {
        let grid = grid_for(track, s_dim, n_dim, w_max)?;
        let (rows, cols) = (grid.s_dim, grid.n_lat());
        let mut sc = Vec::with_capacity(rows * cols);
        let mut nc = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                let (s, n) = grid.cell_center(i, j);
                sc.push(s);
                nc.push(n);
            }
        }
        let shape = [rows, cols];
        let s_arr = arrays::array(py, &shape, sc)?;
        let n_arr = arrays::array(py, &shape, nc)?;
        let out = r#fn.call1((s_arr, n_arr))?;
        let out = arrays::as_f64_array(&out)?;
        check_cube_shape(out.shape(), &grid)?;
        let ro = out.readonly();
        let view = ro.as_array();
        let values: Vec<f64> = view.iter().copied().collect();
        let gm = guard("GripMap.from_function", || {
            GripMap::from_array(grid, default_channels(1), values)
        })?
        .py()?;
        Ok(wrap(gm, Some(track)))
    }

    /// The plateau map: `peak` within `half_width` of the reference line n_ref(s), falling to
    /// `floor` over `falloff` metres. `n_ref` is a float or a tuple of arrays (s, n).
    #[staticmethod]
    #[pyo3(signature = (track, s_dim, n_dim, *, half_width, falloff, n_ref=None, peak=1.0, floor=0.65, w_max=None))]
    #[allow(clippy::too_many_arguments)]
    fn plateau(
        track: &PyTrack,
        s_dim: usize,
        n_dim: usize,
        half_width: f64,
        falloff: f64,
        n_ref: Option<&Bound<'_, PyAny>>,
        peak: f64,
        floor: f64,
        w_max: Option<f64>,
    ) -> PyResult<Self> {
        let line = match n_ref {
            None => RefLine::constant(0.0),
            Some(obj) => {
                if let Ok(t) = obj.cast::<PyTuple>() {
                    if t.len() != 2 {
                        return Err(value_error(
                            "n_ref must be a float or a tuple (s, n) of two arrays",
                        ));
                    }
                    let s = arrays::as_f64_array(&t.get_item(0)?)?;
                    let n = arrays::as_f64_array(&t.get_item(1)?)?;
                    let s: Vec<f64> = s.readonly().as_array().iter().copied().collect();
                    let n: Vec<f64> = n.readonly().as_array().iter().copied().collect();
                    let length = track.inner.length();
                    guard("RefLine.new", || RefLine::new(s, n, length))?.py()?
                } else {
                    let v: f64 = obj.extract().map_err(|_| {
                        value_error("n_ref must be a float or a tuple (s, n) of two arrays")
                    })?;
                    RefLine::constant(v)
                }
            }
        };
        let grid = grid_for(track, s_dim, n_dim, w_max)?;
        let p = Plateau {
            peak,
            floor,
            half_width,
            falloff,
        };
        let gm = guard("GripMap.plateau", || GripMap::plateau(grid, &line, &p))?.py()?;
        Ok(wrap(gm, Some(track)))
    }

    /// A smooth Gaussian random field (deterministic for a seed), clipped to [min, max].
    #[staticmethod]
    #[pyo3(signature = (track, s_dim, n_dim, *, seed, corr_length, mean=0.85, std=0.08, min=0.5, max=1.0, w_max=None))]
    #[allow(clippy::too_many_arguments)]
    fn random_field(
        py: Python<'_>,
        track: &PyTrack,
        s_dim: usize,
        n_dim: usize,
        seed: u64,
        corr_length: f64,
        mean: f64,
        std: f64,
        min: f64,
        max: f64,
        w_max: Option<f64>,
    ) -> PyResult<Self> {
        let grid = grid_for(track, s_dim, n_dim, w_max)?;
        let rf = RandomField {
            seed,
            corr_length,
            mean,
            std,
            min,
            max,
        };
        let gm = py
            .detach(|| guard("GripMap.random_field", || GripMap::random_field(grid, &rf)))?
            .py()?;
        Ok(wrap(gm, Some(track)))
    }

    /// A new map with the zones applied (dicts with exactly the keys
    /// s_start, s_end, n_min, n_max, value, soft).
    fn with_zones(&self, zones: &Bound<'_, PyAny>) -> PyResult<Self> {
        let list = zones
            .cast::<PyList>()
            .map(|l| l.iter().collect::<Vec<_>>())
            .or_else(|_| {
                zones
                    .try_iter()
                    .and_then(|it| it.collect::<PyResult<Vec<_>>>())
            })
            .map_err(|_| value_error("zones must be a list of dicts"))?;
        let zs = list
            .iter()
            .enumerate()
            .map(|(k, z)| zone_from_dict(k, z))
            .collect::<PyResult<Vec<_>>>()?;
        let gm = (*self.inner).clone();
        let gm = guard("GripMap.with_zones", || gm.with_zones(&zs))?.py()?;
        Ok(PyGripMap {
            inner: Arc::new(gm),
        })
    }

    /// θ at (s, n) (bilinear between cell centres) of `channel`; floats for scalars, arrays
    /// (broadcast shape) otherwise.
    #[pyo3(signature = (s, n, channel=0))]
    fn lookup<'py>(
        &self,
        py: Python<'py>,
        s: &Bound<'py, PyAny>,
        n: &Bound<'py, PyAny>,
        channel: usize,
    ) -> PyResult<Bound<'py, PyAny>> {
        if channel >= self.inner.n_channels() {
            return Err(value_error(format!(
                "channel {channel} out of range: the map has {} channel(s) {:?}",
                self.inner.n_channels(),
                self.inner.channels()
            )));
        }
        let b = arrays::broadcast(&[s, n], &["s", "n"])?;
        b.require_finite(&["s", "n"])?;
        let gm = self.inner.clone();
        let (sv, nv) = (&b.values[0], &b.values[1]);
        let out = py.detach(|| {
            guard(
                "GripMap.lookup",
                || -> griprace_env_core::Result<Vec<f64>> {
                    let mut out = vec![0.0; sv.len()];
                    if channel == 0 {
                        gm.lookup_batch(sv, nv, &mut out)?;
                    } else {
                        for (o, (&s, &n)) in out.iter_mut().zip(sv.iter().zip(nv)) {
                            *o = gm.lookup_channel(channel, s, n);
                        }
                    }
                    Ok(out)
                },
            )
        })?;
        arrays::output(py, &b.shape, out.py()?)
    }

    /// θ at (s, n) with the C1 (bicubic) interpolation of channel 0.
    fn lookup_smooth<'py>(
        &self,
        py: Python<'py>,
        s: &Bound<'py, PyAny>,
        n: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let b = arrays::broadcast(&[s, n], &["s", "n"])?;
        b.require_finite(&["s", "n"])?;
        let gm = self.inner.clone();
        let (sv, nv) = (&b.values[0], &b.values[1]);
        let out: Vec<f64> = py.detach(|| {
            guard("GripMap.lookup_smooth", || {
                sv.iter()
                    .zip(nv)
                    .map(|(&s, &n)| gm.lookup_smooth(s, n))
                    .collect()
            })
        })?;
        arrays::output(py, &b.shape, out)
    }

    /// (θ, ∂θ/∂s, ∂θ/∂n) of the smooth interpolation at (s, n).
    fn lookup_smooth_grad<'py>(
        &self,
        py: Python<'py>,
        s: &Bound<'py, PyAny>,
        n: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let b = arrays::broadcast(&[s, n], &["s", "n"])?;
        b.require_finite(&["s", "n"])?;
        let gm = self.inner.clone();
        let (sv, nv) = (&b.values[0], &b.values[1]);
        let (v, ds, dn) = py.detach(|| {
            guard("GripMap.lookup_smooth_grad", || {
                let m = sv.len();
                let (mut v, mut ds, mut dn) = (
                    Vec::with_capacity(m),
                    Vec::with_capacity(m),
                    Vec::with_capacity(m),
                );
                for (&s, &n) in sv.iter().zip(nv) {
                    let (a, b, c) = gm.lookup_smooth_grad(s, n);
                    v.push(a);
                    ds.push(b);
                    dn.push(c);
                }
                (v, ds, dn)
            })
        })?;
        Ok((
            arrays::output(py, &b.shape, v)?,
            arrays::output(py, &b.shape, ds)?,
            arrays::output(py, &b.shape, dn)?,
        ))
    }

    /// θ as a float64 array (s_dim, 2*n_dim), or (C, s_dim, 2*n_dim) when C > 1 (a copy).
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let g = self.inner.grid();
        let c = self.inner.n_channels();
        let shape: Vec<usize> = if c == 1 {
            vec![g.s_dim, g.n_lat()]
        } else {
            vec![c, g.s_dim, g.n_lat()]
        };
        arrays::array(py, &shape, self.inner.theta().to_vec())
    }

    /// Number of cells along s.
    #[getter]
    fn s_dim(&self) -> usize {
        self.inner.grid().s_dim
    }

    /// Number of cells on each side of the reference line (2*n_dim across).
    #[getter]
    fn n_dim(&self) -> usize {
        self.inner.grid().n_dim
    }

    /// Cell length along s [m].
    #[getter]
    fn ds(&self) -> f64 {
        self.inner.grid().ds()
    }

    /// Cell width across the track [m].
    #[getter]
    fn dn(&self) -> f64 {
        self.inner.grid().dn()
    }

    /// Half-width covered by the grid: n ∈ [−w_max, w_max] [m].
    #[getter]
    fn w_max(&self) -> f64 {
        self.inner.grid().w_max
    }

    /// Length covered along s (the track length) [m].
    #[getter]
    fn s_max(&self) -> f64 {
        self.inner.grid().s_max
    }

    /// Names of the channels.
    #[getter]
    fn channels(&self) -> Vec<String> {
        self.inner.channels().to_vec()
    }

    /// Number of channels.
    #[getter]
    fn n_channels(&self) -> usize {
        self.inner.n_channels()
    }

    /// Name of the track the map was built for.
    #[getter]
    fn track_name(&self) -> String {
        self.inner.track_name().to_string()
    }

    /// Saves the map as JSON (bit-exact round trip).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let gm = self.inner.clone();
        py.detach(|| guard("GripMap.save", || gm.save(&path)))?.py()
    }

    /// Loads a map saved with `save`; with `track`, checks that it fits the track.
    #[staticmethod]
    #[pyo3(signature = (path, track=None))]
    fn load(py: Python<'_>, path: PathBuf, track: Option<&PyTrack>) -> PyResult<Self> {
        let gm = py
            .detach(|| guard("GripMap.load", || GripMap::load(&path)))?
            .py()?;
        if let Some(t) = track {
            guard("GripMap.check_track", || gm.check_track(&t.inner))?.py()?;
        }
        Ok(PyGripMap {
            inner: Arc::new(gm),
        })
    }

    /// Memory of this grid against Cartesian grids of the same cell size, as a dict.
    fn memory_report<'py>(&self, py: Python<'py>, track: &PyTrack) -> PyResult<Bound<'py, PyDict>> {
        let r = guard("GripMap.memory_report", || {
            self.inner.memory_report(&track.inner)
        })?;
        let d = PyDict::new(py);
        d.set_item("cell_size_m", r.cell_size_m)?;
        d.set_item("frenet_cells", r.frenet_cells)?;
        d.set_item("frenet_bytes", r.frenet_bytes)?;
        d.set_item("cartesian_bbox_cells", r.cartesian_bbox_cells)?;
        d.set_item("cartesian_bbox_bytes", r.cartesian_bbox_bytes)?;
        d.set_item("cartesian_track_cells", r.cartesian_track_cells)?;
        d.set_item("cartesian_track_bytes", r.cartesian_track_bytes)?;
        d.set_item("saving_vs_bbox", r.saving_vs_bbox)?;
        d.set_item("saving_vs_track", r.saving_vs_track)?;
        Ok(d)
    }

    /// Renders the track coloured by θ (channel `channel`) to a PNG file.
    #[pyo3(signature = (track, path, width=1200, height=900, channel=0, theta_range=None))]
    #[allow(clippy::too_many_arguments)]
    fn render_png(
        &self,
        py: Python<'_>,
        track: &PyTrack,
        path: PathBuf,
        width: u32,
        height: u32,
        channel: usize,
        theta_range: Option<(f64, f64)>,
    ) -> PyResult<()> {
        save_png(
            py,
            track,
            Some(self),
            path,
            width,
            height,
            channel,
            theta_range,
        )
    }

    fn __repr__(&self) -> String {
        let g = self.inner.grid();
        format!(
            "GripMap(track={:?}, s_dim={}, n_dim={}, ds={:.3}, dn={:.3}, channels={:?})",
            self.inner.track_name(),
            g.s_dim,
            g.n_dim,
            g.ds(),
            g.dn(),
            self.inner.channels()
        )
    }
}

#[allow(clippy::too_many_arguments)]
fn save_png(
    py: Python<'_>,
    track: &PyTrack,
    gripmap: Option<&PyGripMap>,
    path: PathBuf,
    width: u32,
    height: u32,
    channel: usize,
    theta_range: Option<(f64, f64)>,
) -> PyResult<()> {
    if width == 0 || height == 0 {
        return Err(value_error(format!(
            "image size must be positive, got {width} x {height}"
        )));
    }
    if let Some(g) = gripmap
        && channel >= g.inner.n_channels()
    {
        return Err(value_error(format!(
            "channel {channel} out of range: the map has {} channel(s)",
            g.inner.n_channels()
        )));
    }
    let t = track.inner.clone();
    let gm = gripmap.map(|g| g.inner.clone());
    py.detach(|| {
        guard("render_png", || {
            crate::render::save_png(
                &t,
                gm.as_deref(),
                width,
                height,
                channel,
                theta_range,
                &path,
            )
        })
    })?
    .py()
}

/// Renders `track` (coloured by `gripmap` when given) to a PNG file.
#[pyfunction]
#[pyo3(signature = (track, gripmap, path, width=1200, height=900, channel=0, theta_range=None))]
#[allow(clippy::too_many_arguments)]
pub fn render_png(
    py: Python<'_>,
    track: &PyTrack,
    gripmap: Option<&PyGripMap>,
    path: PathBuf,
    width: u32,
    height: u32,
    channel: usize,
    theta_range: Option<(f64, f64)>,
) -> PyResult<()> {
    save_png(
        py,
        track,
        gripmap,
        path,
        width,
        height,
        channel,
        theta_range,
    )
}
