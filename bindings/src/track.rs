//! `griprace._core.Track`: a closed 3D ribbon track.

use std::path::PathBuf;
use std::sync::Arc;

use griprace_env_core::track::io::{self, TrackFormat};
use griprace_env_core::track::{Track, TrackSample, builtin};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{self, Broadcast};
use crate::errors::{PyResultExt, guard};

/// A closed 3D ribbon track (reference line, yaw/pitch/banking, signed edges).
#[pyclass(name = "Track", module = "griprace._core", frozen)]
pub struct PyTrack {
    pub inner: Arc<Track>,
}

/// The names and getters of every sampled quantity, in output order.
/// Reads one quantity of a sample.
type Getter = fn(&TrackSample) -> f64;

const SAMPLE_FIELDS: [(&str, Getter); 21] = [
    ("s", |t| t.s),
    ("x", |t| t.x),
    ("y", |t| t.y),
    ("z", |t| t.z),
    ("theta", |t| t.theta),
    ("mu", |t| t.mu),
    ("phi", |t| t.phi),
    ("dtheta", |t| t.dtheta),
    ("dmu", |t| t.dmu),
    ("dphi", |t| t.dphi),
    ("w_right", |t| t.w_right),
    ("w_left", |t| t.w_left),
    ("omega_x", |t| t.omega_x),
    ("omega_y", |t| t.omega_y),
    ("omega_z", |t| t.omega_z),
    ("domega_x", |t| t.domega_x),
    ("domega_y", |t| t.domega_y),
    ("domega_z", |t| t.domega_z),
    ("width", |t| t.w_left - t.w_right),
    ("curvature", |t| t.omega_z),
    ("banking", |t| t.phi),
];

/// Keys of `Track.nodes()`, in the TUM column order.
const NODE_KEYS: [&str; 15] = [
    "s", "x", "y", "z", "theta", "mu", "phi", "dtheta", "dmu", "dphi", "w_right", "w_left",
    "omega_x", "omega_y", "omega_z",
];

impl PyTrack {
    pub fn new(track: Track) -> Self {
        PyTrack {
            inner: Arc::new(track),
        }
    }
}

fn finite(b: &Broadcast, names: &[&str]) -> PyResult<()> {
    b.require_finite(names)
}

#[pymethods]
impl PyTrack {
    /// Loads a track file; `format` is one of "tum3d", "tum_bounds", "racetrack_db",
    /// "procedural" (detected from the file when None).
    #[staticmethod]
    #[pyo3(signature = (path, format=None))]
    fn from_file(py: Python<'_>, path: PathBuf, format: Option<&str>) -> PyResult<Self> {
        let fmt = format.map(TrackFormat::from_name).transpose().py()?;
        let track = py
            .detach(|| guard("Track.from_file", || io::load(&path, fmt)))?
            .py()?;
        Ok(PyTrack::new(track))
    }

    /// This track with its reference line smoothed over `length_m` metres (a periodic cubic
    /// smoothing spline; the edges stay where they are): for noisy surveyed centre lines.
    fn smoothed(&self, py: Python<'_>, length_m: f64) -> PyResult<Self> {
        let t = self.inner.clone();
        let track = py
            .detach(|| guard("Track.smoothed", || t.smoothed(length_m)))?
            .py()?;
        Ok(PyTrack::new(track))
    }

    /// A built-in track by name (see `builtin_tracks()`).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        let track = guard("Track.builtin", || builtin::get(name))?.py()?;
        Ok(PyTrack::new(track))
    }

    /// The track's name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Lap length [m].
    #[getter]
    fn length(&self) -> f64 {
        self.inner.length()
    }

    /// Number of node rows, including the closing row.
    #[getter]
    fn n_nodes(&self) -> usize {
        self.inner.nodes().len()
    }

    /// Number of segments (n_nodes − 1).
    #[getter]
    fn n_segments(&self) -> usize {
        self.inner.n_segments()
    }

    /// max over the nodes of max(w_left, −w_right) [m].
    #[getter]
    fn max_half_width(&self) -> f64 {
        self.inner.max_half_width()
    }

    /// Every interpolated quantity at `s` as a dict (floats for scalar s, arrays otherwise).
    fn sample<'py>(&self, py: Python<'py>, s: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let b = arrays::broadcast(&[s], &["s"])?;
        finite(&b, &["s"])?;
        let track = self.inner.clone();
        let sv = &b.values[0];
        let cols: Vec<Vec<f64>> = py.detach(|| {
            guard("Track.sample", || {
                let samples: Vec<TrackSample> = sv.iter().map(|&s| track.sample(s)).collect();
                SAMPLE_FIELDS
                    .iter()
                    .map(|(_, get)| samples.iter().map(get).collect())
                    .collect()
            })
        })?;
        let d = PyDict::new(py);
        for ((name, _), col) in SAMPLE_FIELDS.iter().zip(cols) {
            d.set_item(*name, arrays::output(py, &b.shape, col)?)?;
        }
        Ok(d)
    }

    /// Frenet (s, n, h) → world (x, y, z); s, n and h broadcast together.
    #[pyo3(signature = (s, n, h=None))]
    fn to_world<'py>(
        &self,
        py: Python<'py>,
        s: &Bound<'py, PyAny>,
        n: &Bound<'py, PyAny>,
        h: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let zero = 0.0f64.into_pyobject(py)?.into_any();
        let h = h.unwrap_or(&zero);
        let b = arrays::broadcast(&[s, n, h], &["s", "n", "h"])?;
        finite(&b, &["s", "n", "h"])?;
        let track = self.inner.clone();
        let (sv, nv, hv) = (&b.values[0], &b.values[1], &b.values[2]);
        let (x, y, z) = py.detach(|| {
            guard("Track.to_world", || {
                let m = sv.len();
                let (mut x, mut y, mut z) = (
                    Vec::with_capacity(m),
                    Vec::with_capacity(m),
                    Vec::with_capacity(m),
                );
                for k in 0..m {
                    let p = track.to_world_h(sv[k], nv[k], hv[k]);
                    x.push(p[0]);
                    y.push(p[1]);
                    z.push(p[2]);
                }
                (x, y, z)
            })
        })?;
        Ok((
            arrays::output(py, &b.shape, x)?,
            arrays::output(py, &b.shape, y)?,
            arrays::output(py, &b.shape, z)?,
        ))
    }

    /// World (x, y, z) → Frenet (s, n, h). Without `s_guess` the first point is projected
    /// globally and every later one is warm-started from the previous point's s; with
    /// `s_guess` (broadcast like x) each point is warm-started from its guess.
    #[pyo3(signature = (x, y, z, s_guess=None))]
    fn to_frenet<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        z: &Bound<'py, PyAny>,
        s_guess: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let mut objs = vec![x, y, z];
        let names = ["x", "y", "z", "s_guess"];
        if let Some(g) = s_guess {
            objs.push(g);
        }
        let b = arrays::broadcast(&objs, &names[..objs.len()])?;
        finite(&b, &names)?;
        let track = self.inner.clone();
        let values = &b.values;
        let (s, n, h) = py.detach(|| {
            guard("Track.to_frenet", || {
                let m = values[0].len();
                let (mut s, mut n, mut h) = (
                    Vec::with_capacity(m),
                    Vec::with_capacity(m),
                    Vec::with_capacity(m),
                );
                let mut prev: Option<f64> = None;
                for k in 0..m {
                    let p = [values[0][k], values[1][k], values[2][k]];
                    let guess = values.get(3).map(|g| g[k]).or(prev);
                    let f = match guess {
                        Some(g) => track.to_frenet_near(p, g),
                        None => track.to_frenet(p),
                    };
                    prev = Some(f.s);
                    s.push(f.s);
                    n.push(f.n);
                    h.push(f.h);
                }
                (s, n, h)
            })
        })?;
        Ok((
            arrays::output(py, &b.shape, s)?,
            arrays::output(py, &b.shape, n)?,
            arrays::output(py, &b.shape, h)?,
        ))
    }

    /// World points of the left and right edges at `s`, moved inwards by `margin` [m]:
    /// a tuple (left, right) of float64 arrays of shape `s.shape + (3,)`.
    #[pyo3(signature = (s, margin=0.0))]
    fn edges<'py>(
        &self,
        py: Python<'py>,
        s: &Bound<'py, PyAny>,
        margin: f64,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        if !margin.is_finite() {
            return Err(crate::errors::value_error(format!(
                "margin must be finite, found {margin}"
            )));
        }
        let b = arrays::broadcast(&[s], &["s"])?;
        finite(&b, &["s"])?;
        let mut shape = b.shape.clone();
        shape.push(3);
        let (mut l, mut r) = (
            Vec::with_capacity(3 * b.len()),
            Vec::with_capacity(3 * b.len()),
        );
        for &sv in &b.values[0] {
            let (pl, pr) = self.inner.edges(sv, margin);
            l.extend_from_slice(&pl);
            r.extend_from_slice(&pr);
        }
        Ok((
            arrays::array(py, &shape, l)?.into_any(),
            arrays::array(py, &shape, r)?.into_any(),
        ))
    }

    /// Track width w_left − w_right at `s` [m].
    fn width<'py>(&self, py: Python<'py>, s: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let b = arrays::broadcast(&[s], &["s"])?;
        finite(&b, &["s"])?;
        let v = b.values[0].iter().map(|&s| self.inner.width(s)).collect();
        arrays::output(py, &b.shape, v)
    }

    /// The node table as a dict of 15 float64 arrays (keys as in `sample`, TUM order).
    fn nodes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (key, col) in NODE_KEYS.iter().zip(self.inner.nodes().columns()) {
            d.set_item(*key, arrays::array(py, &[col.len()], col.clone())?)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Track(name={:?}, length={:.3} m, n_nodes={})",
            self.inner.name(),
            self.inner.length(),
            self.inner.nodes().len()
        )
    }
}

/// Names of the built-in tracks.
#[pyfunction]
pub fn builtin_tracks() -> PyResult<Vec<String>> {
    guard("builtin_tracks", || {
        builtin::names().into_iter().map(String::from).collect()
    })
}
