//! The per-frame world renderer: sizes, cars really drawn in their colours, a cached background
//! (frames differ only near what moved), paths clipped to the track, errors, and frame time.

use std::sync::Arc;
use std::time::Instant;

use griprace_env_core::gg::{GgLookup, Limits};
use griprace_env_core::gripmap::{Grid, GripMap};
use griprace_env_core::render::world::{
    FrameOptions, MIN_CAR_LENGTH_PX, MIN_CAR_WIDTH_PX, PathOverlay, WorldRenderer, car_colour,
};
use griprace_env_core::track::{Track, builtin};
use griprace_env_core::world::start::{Placement, StartConfig};
use griprace_env_core::world::{CarSpec, Command, World, WorldConfig};

use crate::common::{FLAT_LIMITS, uniform_gg};

fn gg() -> Arc<GgLookup> {
    uniform_gg(
        15.0,
        Limits {
            p: 1.6,
            ..FLAT_LIMITS
        },
    )
}

/// θ varying along s and across the track, so the overlay is not flat.
fn truth(track: &Track) -> GripMap {
    let l = track.length();
    let g = Grid::for_track(track, 400, 4, None).unwrap();
    GripMap::from_fn(g, |s, n| {
        1.0 + 0.1 * (std::f64::consts::TAU * s / l).sin() + 0.01 * n
    })
    .unwrap()
}

/// Three point-mass cars on the LVMS oval, far apart, at 30 m/s.
fn world() -> World {
    let track = builtin::get("lvms_oval").unwrap();
    let truth = truth(&track);
    let cfg = WorldConfig {
        start: StartConfig::Given(vec![
            Placement {
                s: 100.0,
                n: 0.0,
                speed: 30.0,
            },
            Placement {
                s: 800.0,
                n: 2.0,
                speed: 30.0,
            },
            Placement {
                s: 1500.0,
                n: -2.0,
                speed: 30.0,
            },
        ]),
        ..WorldConfig::default()
    };
    World::new(
        Arc::new(track),
        Arc::new(truth),
        gg(),
        cfg,
        vec![CarSpec::point_mass(); 3],
    )
    .unwrap()
}

fn renderer(w: &World) -> WorldRenderer {
    WorldRenderer::new(w.track(), Some(w.truth()), FrameOptions::default()).unwrap()
}

fn px(rgb: &[u8], width: u32, x: i64, y: i64) -> [u8; 3] {
    let k = 3 * (y as usize * width as usize + x as usize);
    [rgb[k], rgb[k + 1], rgb[k + 2]]
}

/// Screen position of car `i` and the radius its drawn footprint (with outline and
/// anti-aliasing) can reach.
fn car_px(r: &WorldRenderer, w: &World, i: usize) -> ((f32, f32), f32) {
    let p = w.car(i).pose();
    let (len, wid) = w.car(i).footprint();
    let (lp, wp) = (
        (len * r.scale()).max(MIN_CAR_LENGTH_PX),
        (wid * r.scale()).max(MIN_CAR_WIDTH_PX),
    );
    (r.to_pixel(p.s, p.n), 0.5 * (lp.hypot(wp) as f32) + 2.5)
}

fn near(p: (f32, f32), x: i64, y: i64, r: f32) -> bool {
    (x as f32 + 0.5 - p.0).hypot(y as f32 + 0.5 - p.1) <= r
}

/// Pixels that differ between two frames.
fn diff(a: &[u8], b: &[u8], width: u32) -> Vec<(i64, i64)> {
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .enumerate()
        .filter(|(_, (p, q))| p != q)
        .map(|(k, _)| ((k % width as usize) as i64, (k / width as usize) as i64))
        .collect()
}

#[test]
fn frame_has_the_right_size() {
    let w = world();
    let mut r = renderer(&w);
    assert_eq!(r.size(), (600, 450));
    let img = r.frame(&w, &[], &[]).unwrap();
    assert_eq!((img.width, img.height), (600, 450));
    assert_eq!(img.rgb.len(), 600 * 450 * 3);
    // frame and frame_into agree.
    let mut buf = vec![7u8; 600 * 450 * 3];
    r.frame_into(&w, &[], &[], &mut buf).unwrap();
    assert_eq!(buf, img.rgb);

    let o = FrameOptions {
        width: 320,
        height: 200,
        show_map: false,
        ..FrameOptions::default()
    };
    let mut r = WorldRenderer::new(w.track(), None, o).unwrap();
    assert_eq!(r.size(), (320, 200));
    assert_eq!(r.frame(&w, &[], &[]).unwrap().rgb.len(), 320 * 200 * 3);
}

#[test]
fn cars_are_drawn_in_their_colours() {
    let w = world();
    let mut r = renderer(&w);
    let img = r.frame(&w, &[], &[]).unwrap();
    let colours: Vec<[u8; 3]> = (0..3).map(|i| car_colour(i, true)).collect();
    assert_eq!(colours[0], [228, 26, 28], "car 0 is red");
    assert!(colours[1] != colours[0] && colours[2] != colours[1]);
    assert_ne!(car_colour(0, false), colours[0], "inactive cars are grey");
    for (i, &colour) in colours.iter().enumerate() {
        let ((x, y), rad) = car_px(&r, &w, i);
        assert!(
            x > 0.0 && x < 600.0 && y > 0.0 && y < 450.0,
            "car {i} at {x},{y}"
        );
        assert_eq!(
            px(&img.rgb, 600, x as i64, y as i64),
            colour,
            "car {i} centre pixel"
        );
        // At least the minimum footprint's interior (8 × 4 px less the outline) is solid.
        let mut solid = 0;
        for yy in (y - rad) as i64..=(y + rad) as i64 {
            for xx in (x - rad) as i64..=(x + rad) as i64 {
                if px(&img.rgb, 600, xx, yy) == colour {
                    solid += 1;
                }
            }
        }
        assert!(solid >= 14, "car {i}: {solid} pixels of its colour");
    }
    // No car colour elsewhere: the colours are the cars'.
    let far_from_all = |x: i64, y: i64| {
        (0..3).all(|i| {
            let (p, rad) = car_px(&r, &w, i);
            !near(p, x, y, rad)
        })
    };
    for (k, p) in img.rgb.chunks_exact(3).enumerate() {
        let (x, y) = ((k % 600) as i64, (k / 600) as i64);
        if colours.iter().any(|c| c == p) {
            assert!(!far_from_all(x, y), "car colour at {x},{y}");
        }
    }
}

#[test]
fn background_is_cached_frames_differ_only_near_the_cars() {
    let mut w = world();
    let mut r = renderer(&w);
    let hud = vec!["LAP 1".to_string(), "V 30.0 M/S".to_string()];
    let a = r.frame(&w, &[], &hud).unwrap();
    let before: Vec<_> = (0..3).map(|i| car_px(&r, &w, i)).collect();
    for _ in 0..100 {
        w.step(&[Command::Idle; 3]).unwrap();
    }
    let b = r.frame(&w, &[], &hud).unwrap();
    let after: Vec<_> = (0..3).map(|i| car_px(&r, &w, i)).collect();
    let d = diff(&a.rgb, &b.rgb, 600);
    assert!(!d.is_empty(), "the cars moved");
    for &(x, y) in &d {
        assert!(
            before
                .iter()
                .chain(&after)
                .any(|&(p, rad)| near(p, x, y, rad)),
            "pixel {x},{y} changed away from every car"
        );
    }
    // Every car moved visibly (30 m at ~0.5 px/m) and its old place shows the background.
    for i in 0..3 {
        let ((x0, y0), _) = before[i];
        let ((x1, y1), _) = after[i];
        assert!((x1 - x0).hypot(y1 - y0) > 10.0, "car {i} moved on screen");
        assert_eq!(px(&b.rgb, 600, x1 as i64, y1 as i64), car_colour(i, true));
        assert_ne!(px(&b.rgb, 600, x0 as i64, y0 as i64), car_colour(i, true));
    }
    // Rendering the same state again gives the same picture.
    assert_eq!(r.frame(&w, &[], &hud).unwrap().rgb, b.rgb);
}

#[test]
fn hud_is_drawn_top_left() {
    let w = world();
    let mut r = renderer(&w);
    let plain = r.frame(&w, &[], &[]).unwrap();
    let hud = vec!["T 12.34 S".to_string(), "LAP 2/5  P1".to_string()];
    let with = r.frame(&w, &[], &hud).unwrap();
    let d = diff(&plain.rgb, &with.rgb, 600);
    assert!(d.len() > 50, "{} HUD pixels", d.len());
    for &(x, y) in &d {
        assert!(x < 6 * 11 + 12 && y < 2 * 10 + 12, "HUD pixel at {x},{y}");
    }
    // Black text pixels exist.
    assert!(
        d.iter()
            .any(|&(x, y)| px(&with.rgb, 600, x, y) == [0, 0, 0])
    );
}

#[test]
fn paths_are_drawn_clipped_and_skip_nan() {
    let w = world();
    let mut r = renderer(&w);
    let plain = r.frame(&w, &[], &[]).unwrap();
    // Car 1 is at s = 800: a path ahead of it, away from every car.
    let pts: Vec<(f64, f64)> = (0..=50).map(|k| (900.0 + 8.0 * k as f64, 0.0)).collect();
    let img = r
        .frame(
            &w,
            &[PathOverlay {
                car: 1,
                points: &pts,
            }],
            &[],
        )
        .unwrap();
    let d = diff(&plain.rgb, &img.rgb, 600);
    assert!(!d.is_empty());
    let on_path: Vec<(f32, f32)> = (0..=800)
        .map(|k| r.to_pixel(900.0 + 0.5 * k as f64, 0.0))
        .collect();
    for &(x, y) in &d {
        assert!(
            on_path.iter().any(|&p| near(p, x, y, 3.0)),
            "path pixel {x},{y} off the path"
        );
    }
    // Near the middle the line carries car 1's colour.
    let (mx, my) = r.to_pixel(1100.0, 0.0);
    let c = car_colour(1, true);
    let best = (-2..=2)
        .flat_map(|dy| (-2..=2).map(move |dx| (dx, dy)))
        .map(|(dx, dy)| {
            let p = px(&img.rgb, 600, mx as i64 + dx, my as i64 + dy);
            (0..3).map(|k| p[k].abs_diff(c[k])).max().unwrap()
        })
        .min()
        .unwrap();
    assert!(best <= 40, "closest pixel is {best} off car 1's colour");

    // Points outside the track are clipped to its edges; NaN / infinite points are skipped.
    let s0 = 1000.0;
    let wild = [
        (s0, 1e6),
        (s0 + 100.0, -1e9),
        (f64::NAN, 0.0),
        (s0 + 200.0, 1e6),
    ];
    let edges = [
        (s0, w.track().w_left(s0)),
        (s0 + 100.0, w.track().w_right(s0 + 100.0)),
        (s0 + 200.0, w.track().w_left(s0 + 200.0)),
    ];
    let a = r
        .frame(
            &w,
            &[PathOverlay {
                car: 2,
                points: &wild,
            }],
            &[],
        )
        .unwrap();
    let b = r
        .frame(
            &w,
            &[PathOverlay {
                car: 2,
                points: &edges,
            }],
            &[],
        )
        .unwrap();
    assert_eq!(a.rgb, b.rgb);
    let junk = [(f64::NAN, 1.0), (f64::INFINITY, 0.0), (3.0, f64::NAN)];
    let single = [(500.0, 0.0)];
    let c = r
        .frame(
            &w,
            &[
                PathOverlay {
                    car: 0,
                    points: &junk,
                },
                PathOverlay {
                    car: 0,
                    points: &single,
                },
                PathOverlay {
                    car: 0,
                    points: &[],
                },
            ],
            &[],
        )
        .unwrap();
    assert_eq!(
        c.rgb, plain.rgb,
        "paths without two valid points draw nothing"
    );
}

#[test]
fn bad_options_and_buffers_are_errors() {
    let w = world();
    let track = w.track();
    let map = Some(w.truth());
    let err = |o: FrameOptions, map: Option<&GripMap>| {
        WorldRenderer::new(track, map, o).unwrap_err().to_string()
    };
    let d = FrameOptions::default;
    for width in [0, 10, 63, 16385, u32::MAX] {
        assert!(err(FrameOptions { width, ..d() }, map).contains("width"));
    }
    for height in [0, 63, 20000] {
        assert!(err(FrameOptions { height, ..d() }, map).contains("height"));
    }
    for range in [
        (1.0, 1.0),
        (2.0, 1.0),
        (f64::NAN, 1.0),
        (0.0, f64::INFINITY),
    ] {
        let o = FrameOptions {
            theta_range: Some(range),
            ..d()
        };
        assert!(err(o, map).contains("theta_range"));
    }
    // Too narrow for the track next to the colour bar, fine without the map.
    let narrow = FrameOptions {
        width: 64,
        height: 64,
        ..d()
    };
    assert!(err(narrow, map).contains("width"));
    let no_map = FrameOptions {
        show_map: false,
        ..narrow
    };
    assert!(WorldRenderer::new(track, map, no_map).is_ok());
    // A map of another track.
    let other = Track::circle(100.0, 400, 8.0).unwrap();
    let gm = GripMap::uniform(Grid::for_track(&other, 10, 2, None).unwrap(), 1.0).unwrap();
    let e = err(d(), Some(&gm));
    assert!(e.contains("map") && e.contains("does not match"), "{e}");

    let mut r = renderer(&w);
    for len in [0, 600 * 450 * 3 - 1, 600 * 450 * 3 + 1, 600 * 450 * 4] {
        let mut buf = vec![0u8; len];
        let e = r
            .frame_into(&w, &[], &[], &mut buf)
            .unwrap_err()
            .to_string();
        assert!(e.contains("buffer"), "{e}");
    }
    let pts = [(0.0, 0.0), (10.0, 0.0)];
    let e = r
        .frame(
            &w,
            &[PathOverlay {
                car: 3,
                points: &pts,
            }],
            &[],
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("PathOverlay car"), "{e}");
    // A world on another track.
    let truth = GripMap::uniform(Grid::for_track(&other, 100, 4, None).unwrap(), 1.0).unwrap();
    let w2 = World::new(
        Arc::new(other),
        Arc::new(truth),
        gg(),
        WorldConfig::default(),
        vec![CarSpec::point_mass()],
    )
    .unwrap();
    let e = r.frame(&w2, &[], &[]).unwrap_err().to_string();
    assert!(e.contains("track"), "{e}");
}

#[test]
fn frame_time() {
    let mut w = world();
    let mut r = renderer(&w);
    let paths: Vec<Vec<(f64, f64)>> = (0..3)
        .map(|i| {
            let p = w.car(i).pose();
            (0..100).map(|k| (p.s + 3.0 * k as f64, p.n)).collect()
        })
        .collect();
    let overlays: Vec<PathOverlay> = paths
        .iter()
        .enumerate()
        .map(|(car, points)| PathOverlay { car, points })
        .collect();
    let hud = vec![
        "T 0.00 S".to_string(),
        "LAP 1  P1".to_string(),
        "V 30.0 M/S".to_string(),
    ];
    let mut buf = vec![0u8; 600 * 450 * 3];
    r.frame_into(&w, &overlays, &hud, &mut buf).unwrap();
    let n = 200;
    let mut total = 0.0;
    for _ in 0..n {
        w.step(&[Command::Idle; 3]).unwrap();
        let t0 = Instant::now();
        r.frame_into(&w, &overlays, &hud, &mut buf).unwrap();
        total += t0.elapsed().as_secs_f64();
    }
    println!(
        "600x450 world frame (map, 3 cars, 3 paths, HUD): {:.3} ms mean over {n} frames ({})",
        1e3 * total / n as f64,
        if cfg!(debug_assertions) {
            "debug build"
        } else {
            "release build"
        }
    );
}

/// The frame observer on the race loop: a frame every 5 steps, the cars moving between them,
/// and the ones beyond `max_frames` counted, not kept.
#[test]
fn the_frame_observer_records_a_run() {
    use griprace_env_core::race_loop::{Held, Observer, RaceLoop};
    use griprace_env_core::render::world::FrameObserver;

    let mut w = world();
    let r = renderer(&w);
    let mut frames = FrameObserver::new(r, 5, 3).unwrap();
    let mut drivers = vec![Held(Command::Accel { ax: 1.0, ay: 0.0 }); 3];
    let mut obs: Vec<&mut dyn Observer<Held>> = vec![&mut frames];
    RaceLoop::new()
        .run(&mut w, &mut drivers, &mut obs, 20)
        .unwrap();
    assert_eq!(frames.frames.len(), 3);
    assert_eq!(frames.dropped, 1);
    let (a, b) = (&frames.frames[0], &frames.frames[2]);
    assert_eq!((a.width, a.height), (600, 450));
    assert!(
        !diff(&a.rgb, &b.rgb, a.width).is_empty(),
        "the cars moved between frames"
    );
    assert!(FrameObserver::new(renderer(&w), 0, 3).is_err());
}
