//! Per-frame pictures of a running [`World`], for the Gymnasium env's `rgb_array` mode.
//!
//! A [`WorldRenderer`] draws the track once, with the GripMap overlay and its colour bar when
//! asked (exactly as [`render`](super::render) does, without the caption), into a cached
//! background. Every frame copies that background and draws on it, in this order:
//!
//! * the planned paths ([`PathOverlay`]), polylines in Frenet `(s, n)` stroked in their car's
//!   colour; `n` is clipped to the track band `[w_right(s), w_left(s)]` and points with a NaN
//!   or infinite coordinate are skipped;
//! * every car's footprint as a filled rotated rectangle with a dark outline, in its own colour
//!   ([`car_colour`]: car 0 red, then a fixed palette; inactive cars grey); car 0 is drawn last,
//!   on top;
//! * the HUD lines, top-left, in the built-in bitmap font ([`font`]) on a
//!   translucent white box.
//!
//! Cars are tiny on a large track: a 4.9 m car on the 2.4 km LVMS oval drawn 600 px wide covers
//! about 2.5 px. Each footprint is therefore drawn at least [`MIN_CAR_LENGTH_PX`] ×
//! [`MIN_CAR_WIDTH_PX`] on screen (each side scaled up independently when smaller), so the drawn
//! cars can be larger than the real ones and may overlap on screen while apart on track.
//!
//! A frame allocates nothing beyond tiny-skia's own scratch space (path builders are reused).
//! Measured: a 600 × 450 frame of the LVMS oval with the GripMap overlay, three cars, three
//! paths and a three-line HUD takes about 0.4–0.9 ms (release build on a busy 2-core machine;
//! the `frame_time` test of `tests/core/render_world.rs` prints it).

use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

use super::{Image, RenderOptions, View, bar_space, draw_layers, font, label_scale, paint_rgb};
use crate::error::{Error, Result};
use crate::gripmap::GripMap;
use crate::track::Track;
use crate::world::World;
use crate::world::contact::footprint_corners;

/// Smallest drawn car length on screen \[px\] (see the [module docs](self)).
pub const MIN_CAR_LENGTH_PX: f64 = 10.0;
/// Smallest drawn car width on screen \[px\] (see the [module docs](self)).
pub const MIN_CAR_WIDTH_PX: f64 = 5.0;

/// Colours of the cars: car 0 red, then the rest, cycling.
const PALETTE: [[u8; 3]; 8] = [
    [228, 26, 28],
    [31, 120, 255],
    [255, 140, 0],
    [230, 40, 220],
    [0, 220, 230],
    [150, 80, 30],
    [255, 150, 190],
    [250, 250, 250],
];
/// Colour of inactive cars.
const INACTIVE: [u8; 3] = [140, 140, 140];
/// Outline of the cars.
const OUTLINE: [u8; 3] = [20, 20, 20];

/// The colour car `car` is drawn in: car 0 red, then a fixed palette of eight colours (cycling),
/// grey when not `active`.
pub fn car_colour(car: usize, active: bool) -> [u8; 3] {
    if active {
        PALETTE[car % PALETTE.len()]
    } else {
        INACTIVE
    }
}

/// Options of a world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameOptions {
    /// Image width \[px\] (64..=16384; default 600).
    pub width: u32,
    /// Image height \[px\] (64..=16384; default 450).
    pub height: u32,
    /// Draw the GripMap overlay and its colour bar (default true; needs a map).
    pub show_map: bool,
    /// θ mapped to the ends of the colour map; `None` (default): min..max of the map's first
    /// channel.
    pub theta_range: Option<(f64, f64)>,
}

impl Default for FrameOptions {
    fn default() -> Self {
        FrameOptions {
            width: 600,
            height: 450,
            show_map: true,
            theta_range: None,
        }
    }
}

/// One overlay polyline in Frenet coordinates (a planned path), drawn in the colour of car
/// `car` ([`car_colour`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathOverlay<'a> {
    /// The car whose colour the path is drawn in (must be < the world's number of cars).
    pub car: usize,
    /// Points `(s, n)` \[m\]; `n` is clipped to the track band, non-finite points are skipped.
    pub points: &'a [(f64, f64)],
}

/// A renderer for one world's track: caches the background (track + GripMap overlay + colour
/// bar), draws cars, paths and a HUD per frame (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct WorldRenderer {
    opts: FrameOptions,
    track: Track,
    view: View,
    hud_scale: u32,
    background: Pixmap,
    canvas: Pixmap,
    /// Reused path storage (no allocation per frame).
    builder: Option<PathBuilder>,
}

/// Empty border around the drawing \[px\] for an image of `w × h`.
fn margin(w: u32, h: u32) -> u32 {
    (w.min(h) / 40).clamp(4, 30)
}

fn check_options(track: &Track, map: Option<&GripMap>, o: &FrameOptions) -> Result<()> {
    for (name, v) in [("width", o.width), ("height", o.height)] {
        if !(64..=16384).contains(&v) {
            return Err(Error::invalid(format!(
                "FrameOptions {name} must be in [64, 16384] px, got {v}"
            )));
        }
    }
    if let Some((lo, hi)) = o.theta_range
        && !(lo.is_finite() && hi.is_finite() && lo < hi)
    {
        return Err(Error::invalid(format!(
            "FrameOptions theta_range must be finite with min < max, got ({lo}, {hi})"
        )));
    }
    if let Some(gm) = map {
        gm.check_track(track)
            .map_err(|e| e.context("WorldRenderer map"))?;
        if gm.n_channels() == 0 {
            return Err(Error::invalid("WorldRenderer map has no channels"));
        }
        if o.show_map {
            let ro = render_options(o);
            let room = o.width as f64 - 2.0 * ro.margin_px as f64 - bar_space(&ro) as f64;
            if room < 32.0 {
                return Err(Error::invalid(format!(
                    "FrameOptions width = {} px leaves {room:.0} px for the track next to the \
                     colour bar (need at least 32 px; widen the image or set show_map = false)",
                    o.width
                )));
            }
        }
    }
    Ok(())
}

fn render_options(o: &FrameOptions) -> RenderOptions {
    RenderOptions {
        width: o.width,
        height: o.height,
        margin_px: margin(o.width, o.height),
        channel: 0,
        theta_range: o.theta_range,
    }
}

impl WorldRenderer {
    /// Background for `track` with `map` (the ground truth, usually) drawn once; `map` is
    /// ignored when `opts.show_map` is false. Errors (naming the option) when a size lies
    /// outside 64..=16384 px, `theta_range` is not finite with min < max, the map does not fit
    /// the track, or the image is too narrow for the track next to the colour bar.
    pub fn new(track: &Track, map: Option<&GripMap>, opts: FrameOptions) -> Result<WorldRenderer> {
        check_options(track, map, &opts)?;
        let map = map.filter(|_| opts.show_map);
        let ro = render_options(&opts);
        let (background, view) = draw_layers(track, map, &ro, false)?;
        let canvas = background.clone();
        Ok(WorldRenderer {
            opts,
            track: track.clone(),
            view,
            hud_scale: label_scale(&ro),
            background,
            canvas,
            builder: Some(PathBuilder::with_capacity(64, 64)),
        })
    }

    /// Width, height.
    pub fn size(&self) -> (u32, u32) {
        (self.opts.width, self.opts.height)
    }

    /// The options.
    pub fn options(&self) -> &FrameOptions {
        &self.opts
    }

    /// The pixel position `(x, y)` (x right, y down, pixel centres at `k + 0.5`) of the Frenet
    /// point `(s, n)` of the renderer's track.
    pub fn to_pixel(&self, s: f64, n: f64) -> (f32, f32) {
        let p = self.track.to_world(s, n);
        self.view.px(p[0], p[1])
    }

    /// Pixels per metre of the drawing.
    pub fn scale(&self) -> f64 {
        self.view.scale
    }

    /// Draws one frame into `out` (RGB, row-major, len == 3*w*h; error otherwise): the cached
    /// background, every car's footprint as a filled rotated rectangle in its own colour
    /// (car 0 red-ish, then a fixed palette; inactive cars grey; at least
    /// [`MIN_CAR_LENGTH_PX`] × [`MIN_CAR_WIDTH_PX`]), the paths, and the HUD lines `hud`
    /// (top-left, the built-in bitmap font). No allocation per frame beyond what tiny-skia
    /// needs. Also errors when the world's track is not the renderer's (different length) or a
    /// path names a car the world does not have; nothing is drawn then.
    pub fn frame_into(
        &mut self,
        world: &World,
        paths: &[PathOverlay<'_>],
        hud: &[String],
        out: &mut [u8],
    ) -> Result<()> {
        let (w, h) = (self.opts.width as usize, self.opts.height as usize);
        if out.len() != 3 * w * h {
            return Err(Error::invalid(format!(
                "WorldRenderer frame buffer must hold 3·{w}·{h} = {} bytes (RGB), got {}",
                3 * w * h,
                out.len()
            )));
        }
        let (l, lw) = (self.track.length(), world.track().length());
        if (l - lw).abs() > 1e-6 * l + 1e-3 {
            return Err(Error::invalid(format!(
                "WorldRenderer was built for track {:?} of length {l} m, the world's track {:?} \
                 is {lw} m long",
                self.track.name(),
                world.track().name()
            )));
        }
        let n_cars = world.n_cars();
        if let Some(p) = paths.iter().find(|p| p.car >= n_cars) {
            return Err(Error::invalid(format!(
                "PathOverlay car must be < {n_cars} (the number of cars), got {}",
                p.car
            )));
        }

        self.canvas
            .data_mut()
            .copy_from_slice(self.background.data());
        let mut pb = self.builder.take().unwrap_or_default();
        let line = Stroke {
            width: 1.5 * self.hud_scale as f32,
            ..Stroke::default()
        };
        for p in paths {
            let paint = paint_rgb(car_colour(p.car, world.active(p.car)), 255, true);
            pb = self.stroke_path(pb, p.points, &paint, &line);
        }
        // Car 0 last, on top.
        for i in (1..n_cars).chain(0..1) {
            pb = self.draw_car(pb, world, i);
        }
        self.builder = Some(pb);
        self.draw_hud(hud);

        // The canvas is opaque, so premultiplied RGBA equals straight RGBA.
        for (d, s) in out
            .chunks_exact_mut(3)
            .zip(self.canvas.data().chunks_exact(4))
        {
            d.copy_from_slice(&s[..3]);
        }
        Ok(())
    }

    /// [`frame_into`](Self::frame_into) into a new [`Image`].
    pub fn frame(
        &mut self,
        world: &World,
        paths: &[PathOverlay<'_>],
        hud: &[String],
    ) -> Result<Image> {
        let (w, h) = self.size();
        let mut rgb = vec![0; 3 * w as usize * h as usize];
        self.frame_into(world, paths, hud, &mut rgb)?;
        Ok(Image {
            width: w,
            height: h,
            rgb,
        })
    }

    /// Strokes one Frenet polyline; returns the (cleared) builder for reuse.
    fn stroke_path(
        &mut self,
        mut pb: PathBuilder,
        points: &[(f64, f64)],
        paint: &Paint,
        stroke: &Stroke,
    ) -> PathBuilder {
        pb.clear();
        let mut count = 0usize;
        for &(s, n) in points {
            if !(s.is_finite() && n.is_finite()) {
                continue;
            }
            // max/min rather than clamp: never panics.
            let n = n.max(self.track.w_right(s)).min(self.track.w_left(s));
            let (x, y) = self.to_pixel(s, n);
            if count == 0 {
                pb.move_to(x, y);
            } else {
                pb.line_to(x, y);
            }
            count += 1;
        }
        if count < 2 {
            return pb;
        }
        match pb.finish() {
            Some(path) => {
                self.canvas
                    .stroke_path(&path, paint, stroke, Transform::identity(), None);
                path.clear()
            }
            None => PathBuilder::new(),
        }
    }

    /// Fills and outlines car `i`'s footprint; returns the (cleared) builder for reuse.
    fn draw_car(&mut self, mut pb: PathBuilder, world: &World, i: usize) -> PathBuilder {
        pb.clear();
        let car = world.car(i);
        let pose = car.pose();
        if !(pose.s.is_finite() && pose.n.is_finite() && pose.heading.is_finite()) {
            return pb;
        }
        let (len, wid) = car.footprint();
        let sc = self.view.scale;
        let len = len.max(MIN_CAR_LENGTH_PX / sc);
        let wid = wid.max(MIN_CAR_WIDTH_PX / sc);
        let corners = footprint_corners(&self.track, &pose, len, wid);
        for (k, c) in corners.iter().enumerate() {
            let (x, y) = self.view.px(c[0], c[1]);
            if k == 0 {
                pb.move_to(x, y);
            } else {
                pb.line_to(x, y);
            }
        }
        pb.close();
        match pb.finish() {
            Some(path) => {
                let id = Transform::identity();
                let fill = paint_rgb(car_colour(i, world.active(i)), 255, true);
                self.canvas
                    .fill_path(&path, &fill, FillRule::Winding, id, None);
                let outline = Stroke {
                    width: 1.0,
                    ..Stroke::default()
                };
                self.canvas
                    .stroke_path(&path, &paint_rgb(OUTLINE, 230, true), &outline, id, None);
                path.clear()
            }
            None => PathBuilder::new(),
        }
    }

    fn draw_hud(&mut self, hud: &[String]) {
        if hud.is_empty() {
            return;
        }
        let sc = self.hud_scale;
        let line_h = ((font::GLYPH_H + 3) * sc) as f32;
        let (x, y0) = (6.0f32, 6.0f32);
        let text_w = hud
            .iter()
            .map(|l| font::text_width(l, sc))
            .max()
            .unwrap_or(0) as f32;
        let id = Transform::identity();
        let box_h = hud.len() as f32 * line_h + sc as f32;
        if text_w > 0.0
            && let Some(r) = Rect::from_xywh(
                x - 3.0,
                y0 - 3.0,
                (text_w + 6.0).min(self.opts.width as f32),
                box_h.min(self.opts.height as f32),
            )
        {
            self.canvas
                .fill_rect(r, &paint_rgb([255, 255, 255], 190, false), id, None);
        }
        let black = paint_rgb([0, 0, 0], 255, false);
        for (k, text) in hud.iter().enumerate() {
            let y = y0 + k as f32 * line_h;
            if y > self.opts.height as f32 {
                break;
            }
            font::draw_text(&mut self.canvas, text, x, y, sc, &black);
        }
    }
}

/// The race-loop observer of pictures: a [`WorldRenderer`] frame every `every` steps (the
/// time in the HUD), kept in memory up to `max_frames` (later frames are counted, not kept),
/// for a video or a figure of any run on the loop (a scenario run's extra observers, say).
#[derive(Debug, Clone)]
pub struct FrameObserver {
    renderer: WorldRenderer,
    every: u64,
    step: u64,
    max_frames: usize,
    /// The frames, in order.
    pub frames: Vec<Image>,
    /// Frames due but not kept (beyond `max_frames`).
    pub dropped: usize,
}

impl FrameObserver {
    /// Frames of `renderer` every `every` (≥ 1) steps, at most `max_frames` kept.
    pub fn new(renderer: WorldRenderer, every: usize, max_frames: usize) -> Result<FrameObserver> {
        if every == 0 {
            return Err(Error::invalid("FrameObserver every must be ≥ 1 step"));
        }
        Ok(FrameObserver {
            renderer,
            every: every as u64,
            step: 0,
            max_frames,
            frames: Vec::new(),
            dropped: 0,
        })
    }
}

impl<D> crate::race_loop::Observer<D> for FrameObserver {
    fn on_step(
        &mut self,
        step: &crate::race_loop::StepView<'_, D>,
    ) -> Result<crate::race_loop::Flow> {
        self.step += 1;
        if self.step.is_multiple_of(self.every) {
            if self.frames.len() < self.max_frames {
                let hud = [format!("t = {:.2} s", step.world.time())];
                let img = self.renderer.frame(step.world, &[], &hud)?;
                self.frames.push(img);
            } else {
                self.dropped += 1;
            }
        }
        Ok(crate::race_loop::Flow::Continue)
    }
}
