//! The 2D lidar: analytic scans (a straight corridor, a ring, a car ahead), the beam
//! conventions, errors, determinism, and a property test against the exhaustive scan (bit for
//! bit) and against an independent world-frame ray caster written here.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use griprace_env_core::lidar::{EDGE_TOLERANCE, Lidar, LidarConfig, Obstacle};
use griprace_env_core::track::{Origin, Track, TrackNodes, builtin};
use proptest::prelude::*;

/// A stadium: straights of `a` m along y = ∓`r`, semicircles of radius `r`, edges at ±`w` m,
/// counter-clockwise, nodes about 1 m apart. The first straight runs from x = −a/2 to a/2 at
/// y = −r with heading 0 (its left edge at y = −r + w, its right edge at y = −r − w).
fn stadium(a: f64, r: f64, w: f64) -> Track {
    let l = 2.0 * a + TAU * r;
    let rows = l.round() as usize + 1;
    let mut t = TrackNodes::with_rows(rows);
    for k in 0..rows {
        let s = l * k as f64 / (rows - 1) as f64;
        let (x, y, th, kappa) = if s < a {
            (-a / 2.0 + s, -r, 0.0, 0.0)
        } else if s < a + PI * r {
            let phi = (s - a) / r;
            (a / 2.0 + r * phi.sin(), -r * phi.cos(), phi, 1.0 / r)
        } else if s < 2.0 * a + PI * r {
            (a / 2.0 - (s - a - PI * r), r, PI, 0.0)
        } else {
            let phi = (s - 2.0 * a - PI * r) / r;
            (-a / 2.0 - r * phi.sin(), r * phi.cos(), PI + phi, 1.0 / r)
        };
        t.s[k] = s;
        t.x[k] = x;
        t.y[k] = y;
        t.theta[k] = th;
        t.dtheta[k] = kappa;
        t.w_left[k] = w;
        t.w_right[k] = -w;
    }
    t.omega_from_euler();
    Track::from_nodes("stadium", t, Origin::named("test:stadium")).unwrap()
}

fn scan(l: &Lidar, x: f64, y: f64, yaw: f64, cars: &[Obstacle]) -> Vec<f32> {
    let mut out = vec![f32::NAN; l.beams()];
    l.scan(x, y, yaw, cars, &mut out).unwrap();
    out
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn the_default_is_f1tenths_scan_and_the_beams_follow_the_conventions() {
    let d = LidarConfig::default();
    assert_eq!((d.beams, d.fov, d.range), (1080, 1.5 * PI, 100.0));
    assert_eq!(d.beam_angle(0), -0.75 * PI);
    assert!((d.beam_angle(1079) - 0.75 * PI).abs() < 1e-12);
    let one = LidarConfig { beams: 1, ..d };
    assert_eq!(one.beam_angle(0), 0.0);
    let full = LidarConfig {
        beams: 4,
        fov: TAU,
        range: 10.0,
    };
    assert!(full.is_full_circle());
    let want = [-PI, -FRAC_PI_2, 0.0, FRAC_PI_2];
    for (k, w) in want.iter().enumerate() {
        assert!((full.beam_angle(k) - w).abs() < 1e-12, "beam {k}");
    }
    let half = LidarConfig {
        beams: 3,
        fov: PI,
        range: 10.0,
    };
    assert!(!half.is_full_circle());
    assert_eq!(half.beam_angle(0), -FRAC_PI_2);
    assert_eq!(half.beam_angle(1), 0.0);
    assert_eq!(half.beam_angle(2), FRAC_PI_2);
}

/// In a straight corridor of half-width w with the car at n0 heading along it, beam α reads
/// (w − n0)/sin α on the left and (w + n0)/|sin α| on the right (the corridor's edges are exact
/// straight lines there; the ends and the far straight are beyond the range), else the range.
#[test]
fn a_straight_corridor_reads_the_analytic_distances() {
    let (w, r) = (5.0, 60.0);
    let track = stadium(1000.0, r, w);
    let lidar = Lidar::new(&track, LidarConfig::default()).unwrap();
    let cfg = *lidar.config();
    for n0 in [0.0, 1.5, -3.2] {
        let out = scan(&lidar, 0.0, -r + n0, 0.0, &[]);
        let mut hits = 0;
        for (k, &got) in out.iter().enumerate() {
            let a = cfg.beam_angle(k);
            let t = if a.sin() > 0.0 {
                (w - n0) / a.sin()
            } else if a.sin() < 0.0 {
                (w + n0) / -a.sin()
            } else {
                f64::INFINITY
            };
            let want = t.min(cfg.range);
            hits += (t < cfg.range) as usize;
            assert!(
                (got as f64 - want).abs() <= 1e-4,
                "n0 = {n0}, beam {k} at {a} rad: {got} m, expected {want} m"
            );
        }
        assert!(hits > 1000, "{hits} beams hit the corridor");
    }
    // Heading along the corridor's other direction: the same fan, mirrored.
    let back = scan(&lidar, 0.0, -r + 1.5, PI, &[]);
    let fwd = scan(&lidar, 0.0, -r - 1.5, 0.0, &[]);
    for (a, b) in back.iter().zip(&fwd) {
        assert!((a - b).abs() <= 1e-4, "{a} vs {b}");
    }
}

/// On a ring of centre-line radius R and half-width w (nodes every 0.5 m along the centre line:
/// 628 segments, chords of 0.45 m inside and 0.55 m outside, whose sagitta is at most
/// 6.9e-4 m), every beam from the centre line reads the ray–circle distance to the inner circle
/// (R − w) when it meets it, else to the outer one (R + w), within twice the sagitta plus the
/// edges' simplification tolerance over the cosine of the angle of incidence; beams that graze the inner circle (within 5 cm) are
/// skipped, as the polygon inside it may or may not stop them.
#[test]
fn a_ring_reads_the_ray_circle_distances() {
    let (big_r, w) = (50.0, 5.0);
    let segments = (TAU * big_r / 0.5).round() as usize;
    let track = Track::circle(big_r, segments, w).unwrap();
    let sag = |rho: f64| rho * (1.0 - (PI / segments as f64).cos());
    assert!(sag(big_r + w) < 7e-4);
    let cfg = LidarConfig {
        range: 150.0,
        ..LidarConfig::default()
    };
    let lidar = Lidar::new(&track, cfg).unwrap();
    let (mut checked, mut skipped) = (0, 0);
    for phi in [0.0, 0.3, 2.0, 4.4] {
        let p = [big_r * f64::cos(phi), big_r * f64::sin(phi)];
        for yaw_off in [0.0, 0.4, -1.0] {
            let yaw = phi + FRAC_PI_2 + yaw_off;
            let out = scan(&lidar, p[0], p[1], yaw, &[]);
            for (k, &got) in out.iter().enumerate() {
                let a = yaw + cfg.beam_angle(k);
                let d = [a.cos(), a.sin()];
                let b = p[0] * d[0] + p[1] * d[1];
                let c0 = p[0] * p[0] + p[1] * p[1];
                // Closest approach of the beam's line to the centre.
                let h = (p[0] * d[1] - p[1] * d[0]).abs();
                let inner = big_r - w;
                let (t, rho) = if h < inner && b < 0.0 {
                    (-b - (b * b - c0 + inner * inner).sqrt(), inner)
                } else {
                    let outer = big_r + w;
                    (-b + (b * b - c0 + outer * outer).sqrt(), outer)
                };
                if (h - inner).abs() < 0.05 {
                    skipped += 1;
                    continue;
                }
                let cos_inc = (1.0 - (h / rho).powi(2)).sqrt();
                let tol = (2.0 * sag(rho) + EDGE_TOLERANCE) / cos_inc + 1e-4;
                assert!(
                    (got as f64 - t).abs() <= tol,
                    "phi {phi}, yaw {yaw}, beam {k}: {got} m, expected {t} m (± {tol})"
                );
                checked += 1;
            }
        }
    }
    assert!(
        checked > 10 * skipped,
        "{checked} beams checked, {skipped} skipped"
    );
}

/// A car of length L at distance d straight ahead, same heading: the centre beam reads
/// d − L/2; turned by 90°, d − W/2; the beams beside it see the corridor.
#[test]
fn a_car_ahead_is_seen_at_its_rear() {
    let (w, r) = (6.0, 60.0);
    let track = stadium(1000.0, r, w);
    let (len, wid, d) = (4.8, 1.9, 20.0);
    let y0 = -r + 0.7;
    let car = |yaw: f64| Obstacle {
        x: d,
        y: y0,
        yaw,
        length: len,
        width: wid,
    };
    // 1081 beams over 270°: beam 540 points straight ahead.
    let cfg = LidarConfig {
        beams: 1081,
        ..LidarConfig::default()
    };
    assert!(cfg.beam_angle(540).abs() < 1e-12);
    let lidar = Lidar::new(&track, cfg).unwrap();
    let clear = scan(&lidar, 0.0, y0, 0.0, &[]);
    assert_eq!(clear[540], cfg.range as f32);
    let out = scan(&lidar, 0.0, y0, 0.0, &[car(0.0)]);
    assert!(
        (out[540] as f64 - (d - len / 2.0)).abs() < 1e-5,
        "{}",
        out[540]
    );
    let turned = scan(&lidar, 0.0, y0, 0.0, &[car(FRAC_PI_2)]);
    assert!(
        (turned[540] as f64 - (d - wid / 2.0)).abs() < 1e-5,
        "{}",
        turned[540]
    );
    // The car spans atan(W/2 / (d − L/2)) on either side: 0.054 rad, about 12 beams.
    for (k, &got) in out.iter().enumerate().take(540 + 11).skip(540 - 10) {
        let t = (d - len / 2.0) / cfg.beam_angle(k).cos();
        assert!((got as f64 - t).abs() < 1e-4, "beam {k}: {got}");
    }
    for k in [540 - 20, 540 + 20] {
        assert_eq!(out[k], clear[k], "beam {k} passes beside the car");
    }
    // One beam straight ahead.
    let one = Lidar::new(
        &track,
        LidarConfig {
            beams: 1,
            ..LidarConfig::default()
        },
    )
    .unwrap();
    let out = scan(&one, 0.0, y0, 0.0, &[car(0.0)]);
    assert!((out[0] as f64 - (d - len / 2.0)).abs() < 1e-5, "{}", out[0]);
    // The car out of range, or behind (outside the 270° fan): nothing.
    let far = Obstacle {
        x: 300.0,
        ..car(0.0)
    };
    let behind = Obstacle { x: -d, ..car(0.0) };
    assert_eq!(
        bits(&scan(&lidar, 0.0, y0, 0.0, &[far, behind])),
        bits(&clear)
    );
}

/// The edges are simplified within the tolerance: far fewer segments on the oval (a straight
/// is a few), every node kept at 0, and a bad tolerance is an error naming it.
#[test]
fn the_edges_are_simplified_within_the_tolerance() {
    let track = builtin::get("lvms_oval").unwrap();
    let cfg = LidarConfig::default();
    let count = |l: &Lidar| l.edges().iter().map(|e| e.len() - 1).sum::<usize>();
    let simple = Lidar::new(&track, cfg).unwrap();
    let exact = Lidar::with_edge_tolerance(&track, cfg, 0.0).unwrap();
    assert_eq!(count(&exact), 2 * track.n_segments());
    assert!(
        4 * count(&simple) < 2 * count(&exact),
        "{} of {}",
        count(&simple),
        count(&exact)
    );
    for (e, s) in exact.edges().iter().zip(simple.edges()) {
        // A closed subsequence of the node polyline: its ends are the nodes' ends.
        assert_eq!((e[0], e[e.len() - 1]), (s[0], s[s.len() - 1]));
        assert!(s.iter().all(|p| e.contains(p)));
        assert!(
            s.windows(2)
                .all(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) <= 8.0 + 1e-9)
        );
    }
    for bad in [-0.1, 1.5, f64::NAN] {
        let e = Lidar::with_edge_tolerance(&track, cfg, bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("edge tolerance"), "{e}");
    }
}

#[test]
fn far_from_the_track_every_beam_reads_the_range() {
    let track = builtin::get("ring").unwrap();
    let lidar = Lidar::new(&track, LidarConfig::default()).unwrap();
    for (x, y) in [(5000.0, 0.0), (-3e6, 2e6), (0.0, -1000.0)] {
        let out = scan(&lidar, x, y, 0.3, &[]);
        assert!(out.iter().all(|&v| v == 100.0), "at ({x}, {y})");
    }
}

#[test]
fn bad_configs_name_the_field_and_the_range() {
    let d = LidarConfig::default();
    let cases = [
        (LidarConfig { beams: 0, ..d }, "lidar.beams", "1..=4096"),
        (LidarConfig { beams: 5000, ..d }, "lidar.beams", "1..=4096"),
        (LidarConfig { fov: 0.0, ..d }, "lidar.fov", "(0, 2π]"),
        (LidarConfig { fov: 7.0, ..d }, "lidar.fov", "(0, 2π]"),
        (LidarConfig { fov: f64::NAN, ..d }, "lidar.fov", "finite"),
        (LidarConfig { range: 0.0, ..d }, "lidar.range", "(0, 1000]"),
        (
            LidarConfig { range: 2000.0, ..d },
            "lidar.range",
            "(0, 1000]",
        ),
        (
            LidarConfig {
                range: f64::INFINITY,
                ..d
            },
            "lidar.range",
            "finite",
        ),
    ];
    let track = builtin::get("ring").unwrap();
    for (cfg, field, expected) in cases {
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.starts_with(field) && e.contains(expected), "{e}");
        let e = Lidar::new(&track, cfg).unwrap_err().to_string();
        assert!(e.starts_with(field), "{e}");
    }
    assert!(LidarConfig { fov: TAU, ..d }.validate().is_ok());
    assert!(
        LidarConfig {
            beams: 4096,
            range: 1000.0,
            ..d
        }
        .validate()
        .is_ok()
    );
}

#[test]
fn configs_deserialize_with_defaults_and_refuse_unknown_fields() {
    let c: LidarConfig = serde_json::from_str(r#"{"beams": 360}"#).unwrap();
    assert_eq!(
        c,
        LidarConfig {
            beams: 360,
            ..LidarConfig::default()
        }
    );
    let e = serde_json::from_str::<LidarConfig>(r#"{"beam": 360}"#).unwrap_err();
    assert!(e.to_string().contains("unknown field `beam`"), "{e}");
    let back: LidarConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
}

#[test]
fn bad_scan_arguments_are_errors_and_leave_out_alone() {
    let track = builtin::get("ring").unwrap();
    let lidar = Lidar::new(&track, LidarConfig::default()).unwrap();
    let p = track.to_world(10.0, 0.0);
    let mut short = vec![7.0f32; 1079];
    let e = lidar.scan(p[0], p[1], 0.0, &[], &mut short).unwrap_err();
    assert!(e.to_string().contains("out has 1079 entries"), "{e}");
    assert!(e.to_string().contains("lidar.beams = 1080"), "{e}");
    assert!(short.iter().all(|&v| v == 7.0));
    let mut out = vec![7.0f32; 1080];
    let e = lidar.scan(f64::NAN, p[1], 0.0, &[], &mut out).unwrap_err();
    assert!(e.to_string().contains("pose must be finite"), "{e}");
    let bad = Obstacle {
        x: p[0],
        y: p[1],
        yaw: 0.0,
        length: -1.0,
        width: 2.0,
    };
    let e = lidar.scan(p[0], p[1], 0.0, &[bad], &mut out).unwrap_err();
    assert!(e.to_string().contains("cars[0]"), "{e}");
    let e = lidar
        .scan_reference(p[0], p[1], 0.0, &[], &mut short)
        .unwrap_err();
    assert!(e.to_string().contains("out has 1079"), "{e}");
    assert!(out.iter().all(|&v| v == 7.0));
}

#[test]
fn scans_are_deterministic_across_calls_clones_and_threads() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Lidar>();
    let track = builtin::get("road_course").unwrap();
    let lidar = Lidar::new(&track, LidarConfig::default()).unwrap();
    let poses: Vec<(f64, f64, f64)> = (0..20)
        .map(|k| {
            let s = 211.0 * k as f64;
            let p = track.to_world(s, 2.0 * (k as f64).sin());
            (p[0], p[1], track.sample(s).theta + 0.1 * k as f64)
        })
        .collect();
    let cars = [Obstacle {
        x: poses[3].0 + 8.0,
        y: poses[3].1,
        yaw: 0.5,
        length: 4.8,
        width: 1.9,
    }];
    let first: Vec<Vec<u32>> = poses
        .iter()
        .map(|&(x, y, yaw)| bits(&scan(&lidar, x, y, yaw, &cars)))
        .collect();
    let again: Vec<Vec<u32>> = poses
        .iter()
        .map(|&(x, y, yaw)| bits(&scan(&lidar, x, y, yaw, &cars)))
        .collect();
    assert_eq!(first, again);
    let copy = lidar.clone();
    let threaded: Vec<Vec<u32>> = std::thread::scope(|sc| {
        let handles: Vec<_> = poses
            .iter()
            .map(|&(x, y, yaw)| {
                let copy = &copy;
                sc.spawn(move || bits(&scan(copy, x, y, yaw, &cars)))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(first, threaded);
}

/// An independent ray caster in the world frame: every beam against every projected edge
/// segment (the track's own edge points) and every side of every car.
type Seg = ([f64; 2], [f64; 2]);

/// The world-frame segments: both edges through every node, and the cars' sides.
fn world_segments(track: &Track, cars: &[Obstacle]) -> Vec<Seg> {
    let s = &track.nodes().s;
    let mut segs = Vec::new();
    for right in [false, true] {
        let pts: Vec<[f64; 2]> = s
            .iter()
            .map(|&si| {
                let n = if right {
                    track.w_right(si)
                } else {
                    track.w_left(si)
                };
                let p = track.to_world(si, n);
                [p[0], p[1]]
            })
            .collect();
        segs.extend(pts.windows(2).map(|w| (w[0], w[1])));
    }
    for c in cars {
        let (sn, cs) = c.yaw.sin_cos();
        let corner = |a: f64, b: f64| {
            let (l, w) = (a * c.length / 2.0, b * c.width / 2.0);
            [c.x + l * cs - w * sn, c.y + l * sn + w * cs]
        };
        let k = [
            corner(1.0, 1.0),
            corner(-1.0, 1.0),
            corner(-1.0, -1.0),
            corner(1.0, -1.0),
        ];
        for j in 0..4 {
            segs.push((k[j], k[(j + 1) % 4]));
        }
    }
    segs
}

/// Distance from `p` to the nearest of `segs`.
fn distance_to(segs: &[Seg], p: [f64; 2]) -> f64 {
    segs.iter()
        .map(|&(a, b)| {
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let e2 = ex * ex + ey * ey;
            let (dx, dy) = (p[0] - a[0], p[1] - a[1]);
            let u = if e2 > 0.0 {
                ((dx * ex + dy * ey) / e2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (dx - u * ex).hypot(dy - u * ey)
        })
        .fold(f64::INFINITY, f64::min)
}

fn world_reference(
    track: &Track,
    cfg: &LidarConfig,
    pose: (f64, f64, f64),
    cars: &[Obstacle],
) -> Vec<f64> {
    let (x, y, yaw) = pose;
    let segs = world_segments(track, cars);
    (0..cfg.beams)
        .map(|k| {
            let (dy, dx) = (yaw + cfg.beam_angle(k)).sin_cos();
            let mut best = cfg.range;
            for &(a, b) in &segs {
                let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                let (qx, qy) = (a[0] - x, a[1] - y);
                let den = dx * ey - dy * ex;
                if den == 0.0 {
                    continue;
                }
                let t = (qx * ey - qy * ex) / den;
                let u = (qx * dy - qy * dx) / den;
                if t >= 0.0 && (0.0..=1.0).contains(&u) {
                    best = best.min(t);
                }
            }
            best
        })
        .collect()
}

fn config_strategy() -> impl Strategy<Value = LidarConfig> {
    (
        prop::sample::select(vec![1usize, 2, 7, 64, 360, 1080, 1081]),
        prop::sample::select(vec![0.05, 1.0, 1.5 * PI, TAU - 1e-3, TAU]),
        prop::sample::select(vec![5.0, 30.0, 100.0, 300.0]),
    )
        .prop_map(|(beams, fov, range)| LidarConfig { beams, fov, range })
}

fn car_strategy() -> impl Strategy<Value = (f64, f64, f64, f64, f64)> {
    (
        -30.0f64..30.0,
        -15.0f64..15.0,
        -PI..PI,
        0.0f64..6.0,
        0.0f64..2.5,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// From a random pose on a built-in track (anywhere across the road, any heading) among
    /// random cars: the indexed scan equals the exhaustive one bit for bit, with the edges
    /// simplified (the default) and with every node; the latter equals an independent
    /// world-frame ray caster within the single-precision output's rounding; every hit of the
    /// simplified scan lies within the tolerance of an edge through the nodes or a car, and
    /// every hit of the exact one within it of a simplified edge or a car (no holes).
    #[test]
    fn the_fast_scan_is_the_exhaustive_scan(
        k in 0usize..3,
        u in 0.0f64..1.0,
        v in 0.0f64..=1.0,
        yaw_off in -PI..PI,
        cfg in config_strategy(),
        cars in prop::collection::vec(car_strategy(), 0..4),
    ) {
        let names = ["road_course", "lvms_oval", "ring"];
        let track = builtin::get(names[k]).unwrap();
        let lidar = Lidar::new(&track, cfg).unwrap();
        let exact = Lidar::with_edge_tolerance(&track, cfg, 0.0).unwrap();
        let s = u * track.length();
        let n = track.w_right(s) + v * (track.w_left(s) - track.w_right(s));
        let p = track.to_world(s, n);
        let yaw = track.sample(s).theta + yaw_off;
        let cars: Vec<Obstacle> = cars
            .iter()
            .map(|&(dx, dy, cyaw, length, width)| Obstacle { x: p[0] + dx, y: p[1] + dy, yaw: cyaw, length, width })
            .collect();
        let mut fast = vec![0.0f32; cfg.beams];
        let mut slow = vec![1.0f32; cfg.beams];
        lidar.scan(p[0], p[1], yaw, &cars, &mut fast).unwrap();
        lidar.scan_reference(p[0], p[1], yaw, &cars, &mut slow).unwrap();
        prop_assert_eq!(bits(&fast), bits(&slow), "{} at s = {}, n = {}", names[k], s, n);
        let mut all = vec![0.0f32; cfg.beams];
        exact.scan(p[0], p[1], yaw, &cars, &mut all).unwrap();
        exact.scan_reference(p[0], p[1], yaw, &cars, &mut slow).unwrap();
        prop_assert_eq!(bits(&all), bits(&slow));
        let want = world_reference(&track, &cfg, (p[0], p[1], yaw), &cars);
        let node_segs = world_segments(&track, &cars);
        let mut simple_segs = world_segments(&track, &cars)[2 * track.n_segments()..].to_vec();
        for e in lidar.edges() {
            simple_segs.extend(e.windows(2).map(|w| (w[0], w[1])));
        }
        let tol = EDGE_TOLERANCE + 1e-5 * cfg.range;
        for (j, (&got, &other)) in fast.iter().zip(&all).enumerate() {
            let a = yaw + cfg.beam_angle(j);
            let at = |t: f32| [p[0] + t as f64 * a.cos(), p[1] + t as f64 * a.sin()];
            if (got as f64) < cfg.range {
                let d = distance_to(&node_segs, at(got));
                prop_assert!(d <= tol, "beam {}: hit {} m is {} m off the edges", j, got, d);
            }
            if (other as f64) < cfg.range {
                let d = distance_to(&simple_segs, at(other));
                prop_assert!(d <= tol, "beam {}: exact hit {} m is {} m off", j, other, d);
            }
        }
        for (j, (&got, &w)) in all.iter().zip(&want).enumerate() {
            prop_assert!(
                (got as f64 - w).abs() <= 1e-6 * w.max(1.0),
                "beam {}: {} vs {}", j, got, w
            );
        }
    }
}
