//! g-g-g-v tables: loading, repair, look-up, apparent accelerations and utilisation.

use std::f64::consts::FRAC_PI_2;

use griprace_env_core::gg::{
    AV21_TABLES_PATH, Edge, GgLookup, GgTables, Limits, apparent_accelerations, av21_tables,
    generate_av21, npy, utilisation_diamond, utilisation_polar,
};
use proptest::prelude::*;

use crate::common::{self, shipped_gg_dir, shipped_tables};

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol,
        "{what}: got {a}, expected {b} (tol {tol})"
    );
}

fn minmax(x: impl Iterator<Item = f64>) -> (f64, f64) {
    x.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    })
}

#[test]
fn shipped_tables_shapes_and_ranges() {
    let Some(t) = shipped_tables() else { return };
    assert_eq!((t.v().len(), t.g().len(), t.alpha().len()), (20, 20, 250));
    close(t.v()[0], 10.0, 1e-12, "v min");
    close(t.v()[19], 90.0, 1e-12, "v max");
    close(t.g()[0], 4.905, 1e-9, "g min");
    close(t.g()[19], 34.335, 1e-9, "g max");
    close(t.alpha()[0], -std::f64::consts::PI, 1e-12, "alpha min");
    close(t.alpha()[1] - t.alpha()[0], 0.025234, 1e-6, "alpha step");
    let rho = minmax(
        (0..20)
            .flat_map(|i| (0..20).flat_map(move |j| (0..250).map(move |k| (i, j, k))))
            .map(|(i, j, k)| t.rho_at(i, j, k)),
    );
    close(rho.0, 0.4930, 1e-4, "rho min");
    close(rho.1, 55.1665, 1e-4, "rho max");
    let cells = || (0..20).flat_map(|i| (0..20).map(move |j| (i, j)));
    let l = |f: fn(&Limits) -> f64| minmax(cells().map(|(i, j)| f(&t.limits_at(i, j))));
    let (a, b) = l(|l| l.ax_max);
    close(a, 0.1043, 1e-4, "ax_max min");
    close(b, 20.7303, 1e-4, "ax_max max");
    let (a, b) = l(|l| l.ax_min);
    close(a, -55.1322, 1e-4, "ax_min min");
    close(b, -5.5722, 1e-4, "ax_min max");
    let (a, b) = l(|l| l.ay_max);
    close(a, 7.1407, 1e-4, "ay_max min");
    close(b, 44.5355, 1e-4, "ay_max max");
    let (a, b) = l(|l| l.p);
    assert!(a >= 1.0 - 1e-6 && b <= 2.0 + 1e-6, "p range {a}..{b}");
    assert!(t.rho_at(20, 0, 0).is_nan() && t.limits_at(0, 20).p.is_nan());
}

/// Example rows of the reference's shipped AV21 tables (velocity frame, g̃ = 9.81) with the raw
/// (unrepaired) tables.
#[test]
fn section_3_5_rows() {
    let Some(t) = shipped_tables() else { return };
    let lk = GgLookup::new(&t, 0.0, Edge::Clamp).unwrap();
    // V, ax_max, ax_min, ay_max, p, rho(0), rho(+pi/2), rho(-pi/2)
    let rows = [
        [10.0, 6.95, -14.74, 10.28, 1.81, 10.76, 11.10, 15.09],
        [26.8, 7.25, -16.59, 15.07, 1.25, 15.07, 11.53, 16.64],
        [47.9, 2.16, -19.26, 17.30, 1.72, 17.69, 8.58, 20.52],
        [68.9, 2.23, -24.33, 20.26, 1.93, 20.83, 4.09, 26.35],
        [90.0, 0.19, -31.41, 24.78, 1.99, 24.78, 0.49, 33.98],
    ];
    for r in rows {
        // The table's V values are rounded to 0.1 m/s; use the grid speeds 10 + k·80/19.
        let v = t
            .v()
            .iter()
            .copied()
            .min_by(|a, b| (a - r[0]).abs().total_cmp(&(b - r[0]).abs()))
            .unwrap();
        let d = lk.diamond(v, 9.81);
        let tol = 0.011;
        close(d.ax_max, r[1], tol, &format!("ax_max at {v}"));
        close(d.ax_min, r[2], tol, &format!("ax_min at {v}"));
        close(d.ay_max, r[3], tol, &format!("ay_max at {v}"));
        close(d.p, r[4], tol, &format!("p at {v}"));
        close(lk.rho(v, 9.81, 0.0), r[5], 0.02, &format!("rho(0) at {v}"));
        close(
            lk.rho(v, 9.81, FRAC_PI_2),
            r[6],
            0.02,
            &format!("rho(pi/2) at {v}"),
        );
        close(
            lk.rho(v, 9.81, -FRAC_PI_2),
            r[7],
            0.02,
            &format!("rho(-pi/2) at {v}"),
        );
    }
}

#[test]
fn extrapolation_and_padding() {
    let Some(t) = shipped_tables() else { return };
    let ex = GgLookup::new(&t, 0.0, Edge::Extrapolate).unwrap();
    let cl = GgLookup::new(&t, 0.0, Edge::Clamp).unwrap();
    let d = ex.diamond(95.0, 9.81);
    close(d.ax_min, -33.36, 0.01, "extrapolated ax_min");
    close(d.ay_max, 25.78, 0.01, "extrapolated ay_max");
    let d = cl.diamond(95.0, 9.81);
    close(d.ax_min, -31.41, 0.01, "clamped ax_min");
    close(d.ay_max, 24.78, 0.01, "clamped ay_max");
    // V < 10: the V = 0 row copies V = 10.
    assert_eq!(cl.diamond(3.0, 12.0), cl.diamond(10.0, 12.0));
    assert_eq!(cl.rho(0.0, 12.0, 0.3), cl.rho(10.0, 12.0, 0.3));
    // g̃ = 0: limits and ρ 1e-3, exponent p[V_min, g_min] for every V.
    let p00 = t.limits_at(0, 0).p;
    for v in [0.0, 10.0, 50.0, 90.0] {
        let d = cl.diamond(v, 0.0);
        close(d.ay_max, 1e-3, 1e-15, "pad ay_max");
        close(d.ax_max, 1e-3, 1e-15, "pad ax_max");
        close(d.ax_min, -1e-3, 1e-15, "pad ax_min");
        assert_eq!(d.p, p00);
        close(cl.rho(v, 0.0, 1.0), 1e-3, 1e-15, "pad rho");
    }
    // Halfway to g_min: linear between the pad and the first column.
    let lo = t.limits_at(19, 0);
    let d = cl.diamond(90.0, t.g()[0] / 2.0);
    close(d.ay_max, 0.5 * (1e-3 + lo.ay_max), 1e-12, "half pad ay_max");
    close(d.p, 0.5 * (p00 + lo.p), 1e-12, "half pad p (scalar quirk)");
    // Margin scales limits and ρ, not p.
    let m = GgLookup::new(&t, 0.1, Edge::Clamp).unwrap();
    let (a, b) = (m.diamond(40.0, 15.0), cl.diamond(40.0, 15.0));
    close(a.ay_max, 0.9 * b.ay_max, 1e-12, "margin ay_max");
    assert_eq!(a.p, b.p);
    close(
        m.rho(40.0, 15.0, 2.0),
        0.9 * cl.rho(40.0, 15.0, 2.0),
        1e-12,
        "margin rho",
    );
    // α periodic.
    close(
        cl.rho(40.0, 15.0, 0.7 + std::f64::consts::TAU),
        cl.rho(40.0, 15.0, 0.7),
        1e-9,
        "periodic",
    );
    assert!(cl.rho(f64::NAN, 1.0, 0.0).is_nan() && cl.diamond(1.0, f64::NAN).ax_max.is_nan());
    assert!(GgLookup::new(&t, 1.0, Edge::Clamp).is_err());
}

#[test]
fn repair_lists_known_outliers() {
    let Some(mut t) = shipped_tables() else {
        return;
    };
    let raw = t.clone();
    let rep = t.repair();
    for r in &rep {
        eprintln!(
            "repair [{:2}][{:2}] {} {:.4} -> {:.4}: {}",
            r.iv, r.ig, r.field, r.old, r.new, r.reason
        );
    }
    eprintln!("{} repairs", rep.len());
    // The outliers at g̃ ≈ 9.81 (between the g̃ = 9.552 and 11.101 columns): V = 39.47 (iv 7)
    // and V = 47.89 (iv 9) in the g̃ = 9.552 column (ig 3).
    for iv in [7, 9] {
        let r = rep
            .iter()
            .find(|r| r.iv == iv && r.ig == 3)
            .expect("known outlier repaired");
        assert!(r.old < 1.5 && r.new > 5.0, "{r:?}");
    }
    let lk = GgLookup::new(&t, 0.0, Edge::Clamp).unwrap();
    let raw_lk = GgLookup::new(&raw, 0.0, Edge::Clamp).unwrap();
    for iv in [7, 9] {
        let v = t.v()[iv];
        assert!(raw_lk.diamond(v, 9.81).ax_max < 2.2);
        assert!(
            lk.diamond(v, 9.81).ax_max > 6.0,
            "repaired at {v}: {}",
            lk.diamond(v, 9.81).ax_max
        );
    }
    // Every a_x,max now respects the polar table at α = π/2.
    for iv in 0..20 {
        for ig in 0..20 {
            assert!(t.limits_at(iv, ig).ax_max <= t.ax_max_polar_cap(iv, ig) + 1e-3);
        }
    }
    // Idempotent.
    assert!(t.repair().is_empty());
}

#[test]
fn save_load_round_trip_bit_exact() {
    let Some(t) = shipped_tables() else { return };
    let dir = std::env::temp_dir().join(format!("griprace_gg_rt_{}", std::process::id()));
    t.save_npy_dir(&dir).unwrap();
    let u = GgTables::load_dir(&dir).unwrap();
    assert_eq!(t, u);
    // The shipped file and ours decode to the same bits.
    let src = shipped_gg_dir().unwrap();
    for f in griprace_env_core::gg::FILES {
        let a = npy::read(&src.join(f)).unwrap();
        let b = npy::read(&dir.join(f)).unwrap();
        assert_eq!(a.shape, b.shape);
        assert!(
            a.data
                .iter()
                .zip(&b.data)
                .all(|(x, y)| x.to_bits() == y.to_bits())
        );
        assert_eq!(
            std::fs::read(src.join(f)).unwrap(),
            std::fs::read(dir.join(f)).unwrap(),
            "{f} byte-identical"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The AV21 tables in the crate are what the generator gives today, bit for bit (else:
/// `cargo run --release -p griprace-env-core --example av21_tables -- --write`).
#[test]
fn the_embedded_av21_tables_are_the_generators_output() {
    let embedded = av21_tables().unwrap();
    let generated = generate_av21().unwrap();
    assert!(
        *embedded == generated && embedded.to_le_bytes() == generated.to_le_bytes(),
        "{AV21_TABLES_PATH} is stale: run `cargo run --release -p griprace-env-core --example \
         av21_tables -- --write`"
    );
    assert_eq!(
        (
            embedded.v().len(),
            embedded.g().len(),
            embedded.alpha().len()
        ),
        (9, 8, 72)
    );
}

/// The packed format round-trips exactly; a damaged one is an error naming what is wrong.
#[test]
fn packed_tables_round_trip_and_reject_damage() {
    let t = av21_tables().unwrap();
    let bytes = t.to_le_bytes();
    assert_eq!(GgTables::from_le_bytes(&bytes, "t.ggt").unwrap(), *t);
    let err = |b: &[u8]| GgTables::from_le_bytes(b, "t.ggt").unwrap_err().to_string();
    assert!(err(b"NOPE").contains("no GGT1 header"), "{}", err(b"NOPE"));
    assert!(err(&bytes[..10]).contains("header bytes"));
    let short = err(&bytes[..bytes.len() - 8]);
    assert!(
        short.contains("t.ggt") && short.contains("data bytes"),
        "{short}"
    );
    let mut huge = bytes.clone();
    huge[4..12].copy_from_slice(&u64::MAX.to_le_bytes());
    assert!(err(&huge).contains("overflow"), "{}", err(&huge));
    let mut nan = bytes.clone();
    let at = nan.len() - 8; // the last exponent p
    nan[at..].copy_from_slice(&f64::NAN.to_le_bytes());
    assert!(err(&nan).contains("gg_exponent"), "{}", err(&nan));
}

#[test]
fn malformed_npy_errors_name_the_file() {
    let dir = std::env::temp_dir().join(format!("griprace_gg_bad_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let v: Vec<f64> = (0..5).map(|k| 10.0 + k as f64).collect();
    let g: Vec<f64> = (0..4).map(|k| 5.0 + k as f64).collect();
    let a: Vec<f64> = (0..9).map(|k| -3.0 + 0.75 * k as f64).collect();
    let t = GgTables::from_raw(
        v,
        g,
        a,
        vec![10.0; 5 * 4 * 9],
        vec![5.0; 20],
        vec![-12.0; 20],
        vec![11.0; 20],
        vec![1.5; 20],
    )
    .unwrap();
    t.save_npy_dir(&dir).unwrap();
    assert_eq!(GgTables::load_dir(&dir).unwrap(), t);
    let f = dir.join("ay_max.npy");
    let good = std::fs::read(&f).unwrap();
    // Truncated.
    std::fs::write(&f, &good[..good.len() - 5]).unwrap();
    let e = GgTables::load_dir(&dir).unwrap_err().to_string();
    assert!(e.contains("ay_max.npy") && e.contains("truncated"), "{e}");
    // Wrong dtype.
    let mut d = good.clone();
    let p = d.windows(3).position(|w| w == b"<f8").unwrap();
    d[p..p + 3].copy_from_slice(b"<f4");
    std::fs::write(&f, &d).unwrap();
    let e = GgTables::load_dir(&dir).unwrap_err().to_string();
    assert!(e.contains("ay_max.npy") && e.contains("dtype"), "{e}");
    // Wrong shape.
    npy::write(&f, &[4, 5], &[11.0; 20]).unwrap();
    let e = GgTables::load_dir(&dir).unwrap_err().to_string();
    assert!(e.contains("ay_max.npy") && e.contains("shape"), "{e}");
    // NaN value.
    let mut vals = vec![11.0; 20];
    vals[7] = f64::NAN;
    npy::write(&f, &[5, 4], &vals).unwrap();
    let e = GgTables::load_dir(&dir).unwrap_err().to_string();
    assert!(e.contains("ay_max[1][3]"), "{e}");
    // Missing file.
    std::fs::remove_file(&f).unwrap();
    let e = GgTables::load_dir(&dir).unwrap_err().to_string();
    assert!(e.contains("ay_max.npy"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
    // Non-monotonic axis.
    assert!(
        GgTables::from_raw(
            vec![10.0, 9.0],
            vec![5.0, 6.0],
            vec![-1.0, 1.0],
            vec![1.0; 8],
            vec![1.0; 4],
            vec![-1.0; 4],
            vec![1.0; 4],
            vec![1.5; 4]
        )
        .is_err()
    );
}

/// Apparent-acceleration test vectors (recomputed with the reference's formulas) and the
/// diamond/utilisation rows (gg margin 0.1).
#[test]
fn section_2_2_test_vectors() {
    let Some(data) = common::data_dir() else {
        return;
    };
    let track = common::lvms_racing_line().unwrap();
    let rl = std::fs::read_to_string(data.join("tum3d/lvms_3d_rl_as_ref_dallaraAV21_gg_0.1.csv"))
        .unwrap();
    let rows: Vec<Vec<f64>> = rl
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.trim().parse::<f64>().unwrap())
                .collect()
        })
        .collect();
    let t = shipped_tables().unwrap();
    let lk = GgLookup::new(&t, 0.1, Edge::Clamp).unwrap();
    // s, ã_x, ã_y, g̃, p, ax_min, ax_max, ay_max, ax_avail, u
    let expect = [
        [
            0.000, -0.0155, 15.8293, 12.1349, 1.9299, -30.5185, 0.1957, 24.8934, 23.0667, 0.6359,
        ],
        [
            599.631, -0.0013, 30.8506, 22.5682, 1.5321, -41.4868, 0.4437, 34.6930, 12.7785, 0.8892,
        ],
        [
            1199.262, -0.0056, -2.4364, 9.7405, 1.9949, -28.2023, 0.1746, 22.2217, 28.0299, 0.1096,
        ],
    ];
    for e in expect {
        let r = rows
            .iter()
            .min_by(|a, b| (a[1] - e[0]).abs().total_cmp(&(b[1] - e[0]).abs()))
            .unwrap();
        assert!((r[1] - e[0]).abs() < 1e-3, "row for s = {}", e[0]);
        let (v, n, chi, ax, ay) = (r[2], r[3], r[4], r[5], r[6]);
        let ts = track.sample(r[1]);
        let a = apparent_accelerations(&ts, n, chi, v, ax, ay, false);
        let w = format!("s = {}", e[0]);
        close(a.ax, e[1], 1e-3, &format!("{w} ã_x"));
        close(a.ay, e[2], 1e-3, &format!("{w} ã_y"));
        close(a.g, e[3], 1e-3, &format!("{w} g̃"));
        let c = apparent_accelerations(&ts, n, chi, v, ax, ay, true);
        assert!((c.g - a.g).abs() < 3e-3, "{w}: compat g̃ {} vs {}", c.g, a.g);
        let l = lk.diamond(v, a.g);
        close(l.p, e[4], 1e-3, &format!("{w} p"));
        close(l.ax_min, e[5], 2e-3, &format!("{w} ax_min"));
        close(l.ax_max, e[6], 1e-3, &format!("{w} ax_max"));
        close(l.ay_max, e[7], 2e-3, &format!("{w} ay_max"));
        close(
            GgLookup::ax_available(&l, a.ay),
            e[8],
            2e-3,
            &format!("{w} ax_avail"),
        );
        close(
            utilisation_diamond(&l, 1.0, a.ax, a.ay),
            e[9],
            1e-3,
            &format!("{w} u"),
        );
    }
}

fn synthetic() -> GgLookup {
    let v: Vec<f64> = (0..6).map(|k| 10.0 + 16.0 * k as f64).collect();
    let g: Vec<f64> = (0..5).map(|k| 5.0 + 7.0 * k as f64).collect();
    let na = 73;
    let a: Vec<f64> = (0..na)
        .map(|k| -std::f64::consts::PI + std::f64::consts::TAU * k as f64 / (na - 1) as f64)
        .collect();
    let mut rho = Vec::new();
    for iv in 0..6 {
        for ig in 0..5 {
            for &al in &a {
                rho.push(10.0 + iv as f64 + 0.5 * ig as f64 + 3.0 * al.sin().abs());
            }
        }
    }
    let t = GgTables::from_raw(
        v,
        g,
        a,
        rho,
        vec![6.0; 30],
        vec![-14.0; 30],
        vec![12.0; 30],
        vec![1.6; 30],
    )
    .unwrap();
    GgLookup::new(&t, 0.0, Edge::Clamp).unwrap()
}

proptest! {
    #[test]
    fn utilisation_boundary_and_homogeneity(
        ax_min in -50.0..-2.0f64, ax_max in 0.1..20.0f64, ay_max in 2.0..45.0f64, p in 1.0..2.0f64,
        theta in 0.3..1.5f64, ang in -3.1..3.1f64, k in 0.01..10.0f64,
        v in 0.0..100.0f64, gt in 0.5..40.0f64,
    ) {
        let l = Limits { ax_min, ax_max, ay_max, p };
        let (sa, ca) = ang.sin_cos();
        // Boundary radius along the ray for the θ-scaled diamond.
        let x = sa.abs() / (theta * ax_min.abs());
        let y = ca.abs() / (theta * ay_max);
        let mut r = 1.0 / (x.powf(p) + y.powf(p)).powf(1.0 / p);
        if sa > 0.0 { r = r.min(theta * ax_max / sa); }
        let u = utilisation_diamond(&l, theta, r * sa, r * ca);
        prop_assert!((u - 1.0).abs() < 1e-9, "boundary u = {}", u);
        let (ax, ay) = (sa * 7.0, ca * 7.0);
        let u1 = utilisation_diamond(&l, theta, ax, ay);
        let uk = utilisation_diamond(&l, theta, k * ax, k * ay);
        prop_assert!((uk - k * u1).abs() <= 1e-9 * uk.max(1.0));
        let lk = synthetic();
        let rho = lk.rho(v, gt, ax.atan2(ay));
        let up = utilisation_polar(&lk, v, gt, theta, theta * rho * sa, theta * rho * ca);
        prop_assert!((up - 1.0).abs() < 1e-9);
        let p1 = utilisation_polar(&lk, v, gt, theta, ax, ay);
        let pk = utilisation_polar(&lk, v, gt, theta, k * ax, k * ay);
        prop_assert!((pk - k * p1).abs() <= 1e-9 * pk.max(1.0));
    }
}

#[test]
fn utilisation_edge_cases() {
    let l = Limits {
        ax_min: -10.0,
        ax_max: 5.0,
        ay_max: 8.0,
        p: 1.5,
    };
    assert_eq!(utilisation_diamond(&l, 1.0, 0.0, 0.0), 0.0);
    close(utilisation_diamond(&l, 1.0, 5.0, 0.0), 1.0, 1e-15, "drive");
    close(
        utilisation_diamond(&l, 0.5, -5.0, 0.0),
        1.0,
        1e-15,
        "brake θ",
    );
    close(
        utilisation_diamond(&l, 1.0, 0.0, -8.0),
        1.0,
        1e-15,
        "lateral",
    );
    assert!(utilisation_diamond(&l, 1.0, f64::NAN, 0.0).is_nan());
    assert_eq!(
        utilisation_polar(&synthetic(), 20.0, 10.0, 1.0, 0.0, 0.0),
        0.0
    );
}
