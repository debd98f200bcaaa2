//! g-g-g-v generation from vehicle parameters (after the reference's generation, see
//! ARCHITECTURE.md, References): a few (V, g̃) pairs against the shipped AV21 tables, example
//! rows of the shipped tables, the diamond fit's properties,
//! determinism and option errors. The full grid (accuracy + timing) is in
//! `benches/core/gg_generate.rs`.

use std::f64::consts::{FRAC_PI_2, PI};

use griprace_env_core::gg::Limits;
use griprace_env_core::gg::generate::{GenerateOptions, compare, fit_diamond, generate, linspace};
use griprace_env_core::vehicle::params::VehicleParams;

use crate::common::shipped_tables;

/// One (V, g̃) pair on the shipped α grid.
fn pair(v: f64, g: f64, n_half: usize) -> GenerateOptions {
    GenerateOptions {
        v: vec![v],
        g: vec![g],
        n_half,
        ..GenerateOptions::default()
    }
}

/// The diamond boundary radius at α (velocity frame, from +a_y), symmetric in a_y.
fn rho_diamond(l: &Limits, alpha: f64) -> f64 {
    let (s, c) = alpha.sin_cos();
    let r = ((s.abs() / -l.ax_min).powf(l.p) + (c.abs() / l.ay_max).powf(l.p)).powf(-1.0 / l.p);
    if s > 0.0 { r.min(l.ax_max / s) } else { r }
}

#[test]
fn pairs_match_the_shipped_rows_within_2_percent() {
    let Some(t) = shipped_tables() else { return };
    let params = VehicleParams::av21();
    // (iv, ig): low speed (steering-limited), the spec's re-solve spot (47.89, 9.552), high
    // speed and high load.
    for (iv, ig) in [(0usize, 3usize), (9, 3), (14, 12)] {
        let (v, g) = (t.v()[iv], t.g()[ig]);
        let ours = generate(&params, &pair(v, g, 250)).unwrap();
        assert_eq!(ours.alpha, t.alpha(), "same α grid");
        let reference: Vec<f64> = (0..t.alpha().len())
            .map(|ia| t.rho_at(iv, ig, ia))
            .collect();
        let c = compare(&ours, &reference).unwrap();
        eprintln!(
            "V {v:.2} g̃ {g:.3}: RMS rel {:.3} %, max abs {:.3} m/s², worst α {:+.3} ours {:.3} \
             shipped {:.3}, failed {}",
            100.0 * c.rms_rel,
            c.max_abs,
            ours.alpha[c.worst_cell.2],
            c.worst_ours,
            c.worst_ref,
            ours.failed
        );
        assert!(c.rms_rel <= 0.02, "V {v} g̃ {g}: RMS {}", c.rms_rel);
        assert_eq!(ours.failed, 0);
        if iv == 9 {
            // The reference's own re-solve reproduced this pair to 0.03 m/s².
            assert!(c.max_abs < 0.1, "max abs {}", c.max_abs);
        }
    }
}

#[test]
fn example_rows_of_the_spec() {
    // Rows of the reference's shipped AV21 tables at g̃ = 9.81: ρ(0), ρ(+π/2), ρ(−π/2);
    // n_alpha = 9 puts 0 and ±π/2 on the grid.
    let params = VehicleParams::av21();
    for (v, r0, racc, rbrk) in [(10.0, 10.76, 11.10, 15.09), (90.0, 24.78, 0.49, 33.98)] {
        let opts = GenerateOptions {
            n_alpha: 9,
            ..pair(v, 9.81, 64)
        };
        let o = generate(&params, &opts).unwrap();
        let at = |a: f64| {
            let k = o.alpha.iter().position(|&x| (x - a).abs() < 1e-12).unwrap();
            o.rho[k]
        };
        for (got, want) in [(at(0.0), r0), (at(FRAC_PI_2), racc), (at(-FRAC_PI_2), rbrk)] {
            assert!(
                (got - want).abs() <= 0.02 * want,
                "V {v}: got {got:.3}, spec {want}"
            );
        }
    }
}

#[test]
fn diamond_is_an_inner_approximation() {
    // Synthetic: an exact ellipse with a flat acceleration cap.
    let alpha = linspace(-PI, PI, 250);
    let rho: Vec<f64> = alpha
        .iter()
        .map(|&a: &f64| {
            let (s, c) = a.sin_cos();
            let r = 1.0 / ((s / 20.0).powi(2) + (c / 15.0).powi(2)).sqrt();
            if s > 0.0 { r.min(5.0 / s) } else { r }
        })
        .collect();
    let l = fit_diamond(&alpha, &rho).unwrap();
    assert!((l.p - 2.0).abs() < 0.05, "{l:?}");
    assert!(
        (l.ax_min + 20.0).abs() < 0.3 && (l.ay_max - 15.0).abs() < 0.3,
        "{l:?}"
    );
    assert!((l.ax_max - 5.0).abs() < 0.3, "{l:?}");
    check_inner(&alpha, &rho, &l);
    // The shipped polar rows.
    let Some(t) = shipped_tables() else { return };
    for (iv, ig) in [(0, 0), (5, 10), (12, 3), (19, 19)] {
        let rho: Vec<f64> = (0..t.alpha().len())
            .map(|ia| t.rho_at(iv, ig, ia))
            .collect();
        let l = fit_diamond(t.alpha(), &rho).unwrap();
        check_inner(t.alpha(), &rho, &l);
        let s = t.limits_at(iv, ig);
        eprintln!("cell ({iv}, {ig}): ours {l:?}\n            shipped {s:?}");
    }
}

fn check_inner(alpha: &[f64], rho: &[f64], l: &Limits) {
    assert!((1.0..=2.0).contains(&l.p), "{l:?}");
    assert!(l.ax_min < 0.0 && l.ax_max >= 0.0 && l.ay_max > 0.0, "{l:?}");
    for (&a, &r) in alpha.iter().zip(rho) {
        let d = rho_diamond(l, a);
        assert!(d <= r * (1.0 + 1e-9), "α {a}: diamond {d} > ρ {r} ({l:?})");
    }
}

#[test]
fn deterministic_for_any_thread_count() {
    let params = VehicleParams::av21();
    let opts = GenerateOptions {
        v: vec![20.0, 60.0],
        g: vec![9.81, 20.0],
        n_half: 24,
        n_alpha: 40,
        threads: Some(1),
        ..GenerateOptions::default()
    };
    let a = generate(&params, &opts).unwrap();
    let b = generate(
        &params,
        &GenerateOptions {
            threads: Some(2),
            ..opts.clone()
        },
    )
    .unwrap();
    let c = generate(&params, &opts).unwrap();
    for o in [&b, &c] {
        assert_eq!(a.rho, o.rho);
        assert_eq!(
            (&a.ax_min, &a.ax_max, &a.ay_max, &a.p, a.failed),
            (&o.ax_min, &o.ax_max, &o.ay_max, &o.p, o.failed)
        );
    }
    assert_eq!(a.rho.len(), 2 * 2 * 40);
    assert!(a.rho.iter().all(|r| r.is_finite() && *r > 0.0));
    // Converts into validated tables.
    a.to_tables().unwrap();
}

#[test]
fn bad_options_are_named() {
    let params = VehicleParams::av21();
    let base = || pair(30.0, 9.81, 16);
    let cases: Vec<(GenerateOptions, &str)> = vec![
        (
            GenerateOptions {
                v: vec![],
                ..base()
            },
            "GenerateOptions.v is empty",
        ),
        (
            GenerateOptions {
                g: vec![],
                ..base()
            },
            "GenerateOptions.g is empty",
        ),
        (
            GenerateOptions {
                n_alpha: 7,
                ..base()
            },
            "n_alpha = 7 must lie in [8",
        ),
        (
            GenerateOptions {
                n_half: 2,
                ..base()
            },
            "n_half = 2",
        ),
        (
            GenerateOptions {
                v: vec![f64::NAN],
                ..base()
            },
            "GenerateOptions.v[0] = NaN",
        ),
        (
            GenerateOptions {
                g: vec![9.0, -1.0],
                ..base()
            },
            "GenerateOptions.g[1] = -1",
        ),
        (
            GenerateOptions {
                v: vec![20.0, 10.0],
                ..base()
            },
            "strictly increasing",
        ),
        (
            GenerateOptions {
                theta: f64::NAN,
                ..base()
            },
            "GenerateOptions.theta = NaN",
        ),
        (
            GenerateOptions {
                threads: Some(0),
                ..base()
            },
            "GenerateOptions.threads = 0",
        ),
        (
            GenerateOptions { tol: 0.0, ..base() },
            "GenerateOptions.tol = 0",
        ),
    ];
    for (opts, want) in cases {
        let e = generate(&params, &opts).unwrap_err().to_string();
        assert!(e.contains(want), "{e:?} should contain {want:?}");
    }
    let mut bad = params.clone();
    bad.chassis.m = f64::NAN;
    let e = generate(&bad, &base()).unwrap_err().to_string();
    assert!(e.contains("chassis.m"), "{e}");
    let a = linspace(-PI, PI, 10);
    let e = fit_diamond(&a, &[1.0; 9]).unwrap_err().to_string();
    assert!(e.contains("alpha has 10 values but rho has 9"), "{e}");
    let mut r = vec![1.0; 10];
    r[3] = f64::NAN;
    let e = fit_diamond(&a, &r).unwrap_err().to_string();
    assert!(e.contains("rho[3] = NaN"), "{e}");
    let e = fit_diamond(&a[..4], &r[..4]).unwrap_err().to_string();
    assert!(e.contains("at least 8 angles"), "{e}");
}
