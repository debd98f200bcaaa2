//! Malformed track files give errors that name the file, the line and the problem.

use griprace_env_core::Error;
use griprace_env_core::track::io::load;
use std::path::{Path, PathBuf};

/// A valid TUM 3D file of a flat circle (radius 100 m, 64 segments), as rows of 15 columns.
fn circle_rows() -> Vec<Vec<f64>> {
    let n = 64;
    let r = 100.0;
    let tau = std::f64::consts::TAU;
    (0..=n)
        .map(|i| {
            let a = tau * i as f64 / n as f64;
            let s = r * a;
            let (x, y) = if i == n {
                (r, 0.0)
            } else {
                (r * a.cos(), r * a.sin())
            };
            vec![
                s,
                x,
                y,
                0.0,
                a + tau / 4.0,
                0.0,
                0.0,
                1.0 / r,
                0.0,
                0.0,
                -5.0,
                5.0,
                0.0,
                0.0,
                1.0 / r,
            ]
        })
        .collect()
}

const HEADER: &str = "s_m,x_m,y_m,z_m,theta_rad,mu_rad,phi_rad,dtheta_radpm,dmu_radpm,dphi_radpm,w_tr_right_m,w_tr_left_m,omega_x_radpm,omega_y_radpm,omega_z_radpm";

/// A file written for one test, in a directory of its own that is removed when the value drops.
struct Written {
    _dir: tempfile::TempDir,
    path: PathBuf,
}

impl std::ops::Deref for Written {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

fn write(name: &str, header: &str, rows: &[Vec<String>]) -> Written {
    let dir = tempfile::Builder::new()
        .prefix("griprace-track-errors-")
        .tempdir()
        .unwrap();
    let path = dir.path().join(name);
    let mut text = String::from(header);
    text.push('\n');
    for r in rows {
        text.push_str(&r.join(","));
        text.push('\n');
    }
    std::fs::write(&path, text).unwrap();
    Written { _dir: dir, path }
}

fn as_text(rows: &[Vec<f64>]) -> Vec<Vec<String>> {
    rows.iter()
        .map(|r| r.iter().map(|v| format!("{v:.9}")).collect())
        .collect()
}

fn message(path: &std::path::Path) -> String {
    match load(path, None) {
        Ok(_) => panic!("{} loaded but is malformed", path.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_valid_circle_loads() {
    let p = write("ok.csv", HEADER, &as_text(&circle_rows()));
    let t = load(&p, None).unwrap();
    assert!((t.length() - 200.0 * std::f64::consts::PI).abs() < 1e-6);
}

#[test]
fn missing_column() {
    let rows: Vec<Vec<String>> = as_text(&circle_rows())
        .into_iter()
        .map(|mut r| {
            r.remove(6);
            r
        })
        .collect();
    let header = HEADER.replace(",phi_rad", "");
    let p = write("missing.csv", &header, &rows);
    let m = message(&p);
    assert!(m.contains("missing.csv:1:") && m.contains("phi_rad"), "{m}");
}

#[test]
fn nan_value_names_line_and_column() {
    let mut rows = as_text(&circle_rows());
    rows[9][3] = "nan".into();
    let p = write("nan.csv", HEADER, &rows);
    let m = message(&p);
    // Data row 9 is on line 11 (header is line 1).
    assert!(
        m.contains("nan.csv:11:") && m.contains("z_m") && m.contains("not finite"),
        "{m}"
    );
}

#[test]
fn not_a_number() {
    let mut rows = as_text(&circle_rows());
    rows[3][1] = "abc".into();
    let m = message(&write("text.csv", HEADER, &rows));
    assert!(
        m.contains("text.csv:5:") && m.contains("x_m") && m.contains("not a number"),
        "{m}"
    );
}

#[test]
fn non_closed_track() {
    let mut rows = circle_rows();
    rows.pop();
    let m = message(&write("open.csv", HEADER, &as_text(&rows)));
    assert!(
        m.contains("open.csv:65:") && m.contains("not closed"),
        "{m}"
    );
}

#[test]
fn non_monotonic_s() {
    let mut rows = circle_rows();
    rows[20][0] = rows[18][0];
    let m = message(&write("mono.csv", HEADER, &as_text(&rows)));
    assert!(
        m.contains("mono.csv:22:") && m.contains("s_m") && m.contains("increasing"),
        "{m}"
    );
}

#[test]
fn zero_width() {
    let mut rows = circle_rows();
    rows[30][10] = 0.0;
    rows[30][11] = 0.0;
    let m = message(&write("width.csv", HEADER, &as_text(&rows)));
    assert!(m.contains("width.csv:32:") && m.contains("width"), "{m}");
}

#[test]
fn wrong_field_count() {
    let mut rows = as_text(&circle_rows());
    rows[5].pop();
    let m = message(&write("fields.csv", HEADER, &rows));
    assert!(
        m.contains("fields.csv:7:") && m.contains("expected 15 fields"),
        "{m}"
    );
}

#[test]
fn unknown_header_and_missing_file() {
    let m = message(&write(
        "what.csv",
        "a,b,c",
        &[vec!["1".into(), "2".into(), "3".into()]],
    ));
    assert!(
        m.contains("what.csv:1:") && m.contains("cannot tell the track format"),
        "{m}"
    );
    let e = load(std::path::Path::new("/nonexistent/track.csv"), None).unwrap_err();
    assert!(matches!(e, Error::NotFound { .. }), "{e}");
}

#[test]
fn bounds_errors() {
    let header = "right_bound_x,right_bound_y,right_bound_z,left_bound_x,left_bound_y,left_bound_z";
    let n = 40;
    let mut rows: Vec<Vec<f64>> = (0..=n)
        .map(|i| {
            let a = std::f64::consts::TAU * (i % n) as f64 / n as f64;
            let (c, s) = (a.cos(), a.sin());
            vec![105.0 * c, 105.0 * s, 0.0, 95.0 * c, 95.0 * s, 0.0]
        })
        .collect();
    let ok = write("bounds_ok.csv", header, &as_text(&rows));
    let t = load(&ok, None).unwrap();
    assert!(t.nodes().w_left[0] > 4.99 && t.nodes().w_right[0] < -4.99);
    rows[7][3] = rows[7][0];
    rows[7][4] = rows[7][1];
    let m = message(&write("bounds_zero.csv", header, &as_text(&rows)));
    assert!(
        m.contains("bounds_zero.csv:9:") && m.contains("zero track width"),
        "{m}"
    );
    rows.pop();
    let m = message(&write("bounds_open.csv", header, &as_text(&rows)));
    assert!(m.contains("not closed"), "{m}");
}

#[test]
fn racetrack_db_errors() {
    let header = "# x_m,y_m,w_tr_right_m,w_tr_left_m";
    let n = 30;
    let mut rows: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            vec![200.0 * a.cos(), 100.0 * a.sin(), 5.0, 5.0]
        })
        .collect();
    let t = load(&write("ellipse.csv", header, &as_text(&rows)), None).unwrap();
    assert!(t.length() > 900.0 && t.length() < 1000.0, "{}", t.length());
    rows[4][3] = 0.0;
    let m = message(&write("db_zero.csv", header, &as_text(&rows)));
    assert!(
        m.contains("db_zero.csv:6:") && m.contains("w_tr_left_m"),
        "{m}"
    );
}
