//! Top-down pictures of a track and its GripMap.
//!
//! The track is drawn in world xy (z ignored), aspect ratio preserved, y up. With a GripMap each
//! cell is filled as a quad between `P(s, n)` corners, clipped to the track band
//! `[w_right(s), w_left(s)]` and coloured with a viridis-like perceptual colour map over
//! `theta_range` (default: min..max of the channel). Both track edges are stroked in black and
//! the reference line dashed. A vertical colour bar on the right runs from the minimum (bottom
//! tick) to the maximum (top tick), labelled with their values in a small built-in bitmap font
//! ([`font`]); a caption in the top-left corner names the track, its length and the grid.
//!
//! Per-frame pictures of a running world (cars, planned paths, a HUD over a cached background)
//! are drawn by [`world::WorldRenderer`].

pub mod font;
pub mod world;

use std::path::Path as FsPath;

use tiny_skia::{
    Color, FillRule, Paint, Path, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform,
};

use crate::error::{Error, Result};
use crate::gripmap::GripMap;
use crate::track::Track;

/// Options of [`render`].
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Image width \[px\] (64..=16384).
    pub width: u32,
    /// Image height \[px\] (64..=16384).
    pub height: u32,
    /// Empty border around the drawing \[px\]; `2·margin_px` must leave at least 32 px.
    pub margin_px: u32,
    /// GripMap channel to draw.
    pub channel: usize,
    /// θ mapped to the ends of the colour map; `None`: min..max of the channel.
    pub theta_range: Option<(f64, f64)>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 1200,
            height: 900,
            margin_px: 30,
            channel: 0,
            theta_range: None,
        }
    }
}

/// An 8-bit RGB image, rows top to bottom, `rgb.len() == 3·width·height`.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width \[px\].
    pub width: u32,
    /// Height \[px\].
    pub height: u32,
    /// Pixels, `[r, g, b]` row-major.
    pub rgb: Vec<u8>,
}

/// Viridis-like anchors at t = 0, 1/8, …, 1 (interpolated linearly).
const CMAP: [[f64; 3]; 9] = [
    [68.0, 1.0, 84.0],
    [71.0, 44.0, 123.0],
    [59.0, 82.0, 139.0],
    [44.0, 114.0, 142.0],
    [33.0, 145.0, 140.0],
    [39.0, 173.0, 129.0],
    [92.0, 200.0, 99.0],
    [170.0, 220.0, 50.0],
    [253.0, 231.0, 37.0],
];

/// The colour of `t ∈ [0, 1]` (clamped; NaN → 0) in the built-in perceptual colour map.
pub fn colormap(t: f64) -> [u8; 3] {
    let t = if t > 0.0 { t.min(1.0) } else { 0.0 } * (CMAP.len() - 1) as f64; // NaN → 0
    let k = (t.floor() as usize).min(CMAP.len() - 2);
    let f = t - k as f64;
    let (a, b) = (CMAP[k], CMAP[k + 1]);
    [0, 1, 2].map(|c| (a[c] + f * (b[c] - a[c])).round() as u8)
}

const BAR_W: f32 = 22.0;
const BAR_GAP: f32 = 24.0;
const TICK: f32 = 8.0;

pub(crate) fn paint_rgb(c: [u8; 3], a: u8, aa: bool) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(c[0], c[1], c[2], a);
    p.anti_alias = aa;
    p
}

fn validate(track: &Track, gm: Option<&GripMap>, o: &RenderOptions) -> Result<Option<(f64, f64)>> {
    for (name, v) in [("width", o.width), ("height", o.height)] {
        if !(64..=16384).contains(&v) {
            return Err(Error::invalid(format!(
                "RenderOptions {name} must be in [64, 16384] px, got {v}"
            )));
        }
    }
    if 2 * o.margin_px as u64 + 32 > o.width.min(o.height) as u64 {
        return Err(Error::invalid(format!(
            "RenderOptions margin_px must leave at least 32 px: 2·margin_px + 32 ≤ {}, got margin_px = {}",
            o.width.min(o.height),
            o.margin_px
        )));
    }
    let Some(gm) = gm else { return Ok(None) };
    gm.check_track(track)?;
    if o.channel >= gm.n_channels() {
        return Err(Error::invalid(format!(
            "RenderOptions channel must be < {} (the number of GripMap channels), got {}",
            gm.n_channels(),
            o.channel
        )));
    }
    let (lo, hi) = match o.theta_range {
        Some((lo, hi)) => {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(Error::invalid(format!(
                    "RenderOptions theta_range must be finite with min < max, got ({lo}, {hi})"
                )));
            }
            (lo, hi)
        }
        None => {
            let (lo, hi) = gm.min_max(o.channel).unwrap_or((0.0, 1.0));
            if hi - lo < 1e-9 {
                (lo - 0.05, hi + 0.05)
            } else {
                (lo, hi)
            }
        }
    };
    Ok(Some((lo, hi)))
}

/// World xy → pixel mapping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct View {
    /// Pixels per metre.
    pub(crate) scale: f64,
    cx: f64,
    cy: f64,
    ox: f64,
    oy: f64,
}

impl View {
    pub(crate) fn px(&self, x: f64, y: f64) -> (f32, f32) {
        (
            (self.ox + (x - self.cx) * self.scale) as f32,
            (self.oy - (y - self.cy) * self.scale) as f32,
        )
    }
}

fn polyline(view: &View, pts: &[[f64; 2]], close: bool) -> Option<Path> {
    let mut pb = PathBuilder::new();
    for (k, p) in pts.iter().enumerate() {
        let (x, y) = view.px(p[0], p[1]);
        if k == 0 {
            pb.move_to(x, y);
        } else {
            pb.line_to(x, y);
        }
    }
    if close {
        pb.close();
    }
    pb.finish()
}

fn draw(track: &Track, gm: Option<&GripMap>, o: &RenderOptions) -> Result<Pixmap> {
    draw_layers(track, gm, o, true).map(|(pm, _)| pm)
}

/// The picture of [`render`] (with the caption when `caption`) and its xy → pixel mapping.
pub(crate) fn draw_layers(
    track: &Track,
    gm: Option<&GripMap>,
    o: &RenderOptions,
    caption: bool,
) -> Result<(Pixmap, View)> {
    let range = validate(track, gm, o)?;
    let mut pm = Pixmap::new(o.width, o.height).ok_or_else(|| {
        Error::invalid(format!("cannot allocate a {}×{} image", o.width, o.height))
    })?;
    pm.fill(Color::WHITE);
    let l = track.length();
    let m = o.margin_px as f64;
    let bar_space = if range.is_some() {
        bar_space(o) as f64
    } else {
        0.0
    };
    let (pw, ph) = (
        o.width as f64 - 2.0 * m - bar_space,
        o.height as f64 - 2.0 * m,
    );

    // Outline samples.
    let n_out = (track.n_segments() * 4).clamp(2000, 200_000);
    let mut left = Vec::with_capacity(n_out);
    let mut right = Vec::with_capacity(n_out);
    let mut refl = Vec::with_capacity(n_out);
    for k in 0..n_out {
        let s = l * k as f64 / n_out as f64;
        let (a, b) = track.edges(s, 0.0);
        let p = track.to_world(s, 0.0);
        left.push([a[0], a[1]]);
        right.push([b[0], b[1]]);
        refl.push([p[0], p[1]]);
    }
    let mut bb = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in left.iter().chain(&right).chain(&refl) {
        bb = [
            bb[0].min(p[0]),
            bb[1].min(p[1]),
            bb[2].max(p[0]),
            bb[3].max(p[1]),
        ];
    }
    let (bw, bh) = ((bb[2] - bb[0]).max(1e-9), (bb[3] - bb[1]).max(1e-9));
    let view = View {
        scale: (pw / bw).min(ph / bh),
        cx: 0.5 * (bb[0] + bb[2]),
        cy: 0.5 * (bb[1] + bb[3]),
        ox: m + 0.5 * pw,
        oy: m + 0.5 * ph,
    };
    let id = Transform::identity();

    // Track surface (band between the edges).
    let mut pb = PathBuilder::new();
    for ring in [&left, &right] {
        for (k, p) in ring.iter().enumerate() {
            let (x, y) = view.px(p[0], p[1]);
            if k == 0 {
                pb.move_to(x, y)
            } else {
                pb.line_to(x, y)
            }
        }
        pb.close();
    }
    if let Some(path) = pb.finish() {
        pm.fill_path(
            &path,
            &paint_rgb([215, 215, 215], 255, true),
            FillRule::EvenOdd,
            id,
            None,
        );
    }

    if let (Some(gm), Some((lo, hi))) = (gm, range) {
        draw_cells(&mut pm, track, gm, o.channel, (lo, hi), &view);
        draw_bar(&mut pm, o, (lo, hi));
    }
    if caption {
        draw_caption(&mut pm, track, gm, o);
    }

    let edge_paint = paint_rgb([0, 0, 0], 255, true);
    let edge_stroke = Stroke {
        width: 1.5,
        ..Stroke::default()
    };
    for ring in [&left, &right] {
        if let Some(path) = polyline(&view, ring, true) {
            pm.stroke_path(&path, &edge_paint, &edge_stroke, id, None);
        }
    }
    let (ref_colour, ref_alpha) = if gm.is_some() {
        ([255, 255, 255], 220)
    } else {
        ([80, 80, 80], 255)
    };
    let ref_stroke = Stroke {
        width: 1.0,
        dash: StrokeDash::new(vec![6.0, 4.0], 0.0),
        ..Stroke::default()
    };
    if let Some(path) = polyline(&view, &refl, true) {
        pm.stroke_path(
            &path,
            &paint_rgb(ref_colour, ref_alpha, true),
            &ref_stroke,
            id,
            None,
        );
    }
    Ok((pm, view))
}

fn draw_cells(
    pm: &mut Pixmap,
    track: &Track,
    gm: &GripMap,
    channel: usize,
    range: (f64, f64),
    view: &View,
) {
    let g = *gm.grid();
    let (ds, dn, n_lat) = (g.ds(), g.dn(), g.n_lat());
    let theta = gm.channel(channel);
    // Sub-divide long cells so curved cells follow the track (≤ ~3 px per piece).
    let sub = ((ds * view.scale / 3.0).ceil() as usize).clamp(1, 64);
    let n_st = g.s_dim * sub;
    // Frame at every sub-station (the last one closes the lap).
    let stations: Vec<([f64; 3], [f64; 3], f64, f64)> = (0..=n_st)
        .map(|k| {
            let s = g.s_max * k as f64 / n_st as f64;
            let (p, [_, nh, _]) = track.point_frame(s);
            (p, nh, track.w_right(s), track.w_left(s))
        })
        .collect();
    let id = Transform::identity();
    let at = |st: &([f64; 3], [f64; 3], f64, f64), n: f64| {
        view.px(st.0[0] + n * st.1[0], st.0[1] + n * st.1[1])
    };
    for i in 0..g.s_dim {
        for j in 0..n_lat {
            let v = theta[i * n_lat + j];
            let paint = paint_rgb(colormap((v - range.0) / (range.1 - range.0)), 255, false);
            let (n0, n1) = (-g.w_max + j as f64 * dn, -g.w_max + (j + 1) as f64 * dn);
            for q in 0..sub {
                let (a, b) = (&stations[i * sub + q], &stations[i * sub + q + 1]);
                let clip = |st: &([f64; 3], [f64; 3], f64, f64)| {
                    let lo = n0.max(st.2);
                    let hi = n1.min(st.3);
                    (lo.min(hi), hi.max(lo.min(hi)), lo < hi)
                };
                let (alo, ahi, aok) = clip(a);
                let (blo, bhi, bok) = clip(b);
                if !aok && !bok {
                    continue;
                }
                let pts = [at(a, alo), at(a, ahi), at(b, bhi), at(b, blo)];
                let mut pb = PathBuilder::new();
                pb.move_to(pts[0].0, pts[0].1);
                for p in &pts[1..] {
                    pb.line_to(p.0, p.1);
                }
                pb.close();
                if let Some(path) = pb.finish() {
                    pm.fill_path(&path, &paint, FillRule::Winding, id, None);
                }
            }
        }
    }
}

/// Font scale of the labels: 2 on images at least 800 px wide, else 1.
pub(crate) fn label_scale(o: &RenderOptions) -> u32 {
    if o.width >= 800 { 2 } else { 1 }
}

/// Width of the label column right of the colour bar's ticks.
fn label_width(o: &RenderOptions) -> f32 {
    let sc = label_scale(o);
    (font::text_width("0.000", sc) + 4 * sc) as f32
}

/// Horizontal space taken by the colour bar, its ticks and labels.
pub(crate) fn bar_space(o: &RenderOptions) -> f32 {
    BAR_W + BAR_GAP + TICK + label_width(o)
}

fn draw_caption(pm: &mut Pixmap, track: &Track, gm: Option<&GripMap>, o: &RenderOptions) {
    let sc = label_scale(o);
    let paint = paint_rgb([0, 0, 0], 255, false);
    let x = (o.margin_px as f32).max(4.0);
    let line_h = ((font::GLYPH_H + 3) * sc) as f32;
    let mut y = 4.0f32;
    let mut lines = vec![format!("{}  L = {:.1} M", track.name(), track.length())];
    if let Some(gm) = gm {
        let g = gm.grid();
        lines.push(format!(
            "GRIPMAP {}: {} × {} CELLS, DS {:.2} M, DN {:.2} M",
            gm.channels()
                .get(o.channel)
                .map(String::as_str)
                .unwrap_or("?"),
            g.s_dim,
            g.n_lat(),
            g.ds(),
            g.dn()
        ));
    }
    for line in lines {
        font::draw_text(pm, &line, x, y, sc, &paint);
        y += line_h;
    }
}

fn draw_bar(pm: &mut Pixmap, o: &RenderOptions, (lo, hi): (f64, f64)) {
    let id = Transform::identity();
    let m = o.margin_px as f32;
    let x0 = o.width as f32 - m - label_width(o) - TICK - BAR_W;
    let (top, bottom) = (
        m + 0.1 * (o.height as f32 - 2.0 * m),
        o.height as f32 - m - 0.1 * (o.height as f32 - 2.0 * m),
    );
    let h = (bottom - top).max(2.0);
    let rows = h.ceil() as usize;
    for r in 0..rows {
        let t = 1.0 - (r as f64 + 0.5) / rows as f64;
        if let Some(rect) = Rect::from_xywh(x0, top + r as f32, BAR_W, 1.0) {
            pm.fill_rect(rect, &paint_rgb(colormap(t), 255, false), id, None);
        }
    }
    let black = paint_rgb([0, 0, 0], 255, false);
    let frame = [
        (x0 - 1.0, top - 1.0, BAR_W + 2.0, 1.0),
        (x0 - 1.0, top + h, BAR_W + 2.0, 1.0),
        (x0 - 1.0, top - 1.0, 1.0, h + 2.0),
        (x0 + BAR_W, top - 1.0, 1.0, h + 2.0),
        // Min and max ticks, and a half-way tick.
        (x0 + BAR_W, top - 1.0, TICK, 2.0),
        (x0 + BAR_W, top + h - 1.0, TICK, 2.0),
        (x0 + BAR_W, top + 0.5 * h - 0.5, 0.5 * TICK, 1.0),
    ];
    for (x, y, w, hh) in frame {
        if let Some(rect) = Rect::from_xywh(x, y, w, hh) {
            pm.fill_rect(rect, &black, id, None);
        }
    }
    let sc = label_scale(o);
    let half = (font::GLYPH_H * sc) as f32 / 2.0;
    let lx = x0 + BAR_W + TICK + 2.0 * sc as f32;
    for (v, y) in [(hi, top), (0.5 * (lo + hi), top + 0.5 * h), (lo, top + h)] {
        font::draw_text(pm, &format!("{v:.3}"), lx, y - half, sc, &black);
    }
    let title = "θ";
    let tw = font::text_width(title, sc) as f32;
    font::draw_text(
        pm,
        title,
        x0 + 0.5 * (BAR_W - tw),
        top - 6.0 - 2.0 * half,
        sc,
        &black,
    );
}

/// Draws `track` (and `gm` over it, if given) top-down; see the [module docs](self).
/// Errors when the options are out of range, the channel does not exist or the map does not
/// fit the track ([`GripMap::check_track`]).
pub fn render(track: &Track, gm: Option<&GripMap>, opts: &RenderOptions) -> Result<Image> {
    let pm = draw(track, gm, opts)?;
    let mut rgb = Vec::with_capacity(pm.data().len() / 4 * 3);
    // The background is opaque, so premultiplied RGBA equals straight RGBA here.
    for px in pm.data().chunks_exact(4) {
        rgb.extend_from_slice(&px[..3]);
    }
    Ok(Image {
        width: opts.width,
        height: opts.height,
        rgb,
    })
}

/// [`render`] encoded as PNG bytes.
pub fn render_png(track: &Track, gm: Option<&GripMap>, opts: &RenderOptions) -> Result<Vec<u8>> {
    let pm = draw(track, gm, opts)?;
    pm.encode_png()
        .map_err(|e| Error::invalid(format!("PNG encoding failed: {e}")))
}

/// [`render_png`] written to `path`.
pub fn save_png(
    track: &Track,
    gm: Option<&GripMap>,
    opts: &RenderOptions,
    path: &FsPath,
) -> Result<()> {
    let png = render_png(track, gm, opts)?;
    crate::error::write_file(path, &png)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gripmap::Grid;

    fn circle(r: f64, w: f64) -> Track {
        Track::circle(r, 400, w).unwrap()
    }

    #[test]
    fn renders_cells_edges_and_bar() {
        let track = circle(100.0, 10.0);
        let g = Grid::for_track(&track, 100, 5, None).unwrap();
        // θ = 0 on the right half (n < 0), 1 on the left half.
        let gm = GripMap::from_fn(g, |_, n| if n < 0.0 { 0.0 } else { 1.0 }).unwrap();
        let o = RenderOptions {
            width: 400,
            height: 300,
            margin_px: 10,
            ..RenderOptions::default()
        };
        let img = render(&track, Some(&gm), &o).unwrap();
        assert_eq!(img.rgb.len(), 400 * 300 * 3);
        let px = |x: usize, y: usize| {
            let k = 3 * (y * 400 + x);
            [img.rgb[k], img.rgb[k + 1], img.rgb[k + 2]]
        };
        // Plot area 400 − 20 − bar_space wide, 280 high → scale 280/220.
        let scale = 280.0 / 220.0;
        let (cx, cy) = (10.0 + 0.5 * (400.0 - 20.0 - bar_space(&o) as f64), 150.0);
        assert_eq!(px(cx as usize, cy as usize), [255, 255, 255]);
        // On the +x axis: the outer half (n < 0, θ = 0) at r = 105, the inner at r = 95.
        let at_r = |r: f64| px((cx + r * scale) as usize, cy as usize);
        assert_eq!(at_r(105.0), colormap(0.0));
        assert_eq!(at_r(95.0), colormap(1.0));
        // The colour bar: top is the maximum colour, bottom the minimum.
        let bx = 400 - 10 - label_width(&o) as usize - 8 - 11;
        // Bar rows 38..262 (10 % of the plot height free above and below).
        assert_eq!(px(bx, 38), colormap(1.0 - 0.5 / 224.0));
        assert_eq!(px(bx, 261), colormap(0.5 / 224.0));
        assert_eq!(px(bx, 36), [255, 255, 255]);
        let png = render_png(&track, Some(&gm), &o).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert!(render_png(&track, None, &o).is_ok());
    }

    #[test]
    fn rejects_bad_options() {
        let track = circle(100.0, 10.0);
        let g = Grid::for_track(&track, 10, 2, None).unwrap();
        let gm = GripMap::uniform(g, 1.0).unwrap();
        let err = |o: RenderOptions, gm: Option<&GripMap>| {
            render(&track, gm, &o).unwrap_err().to_string()
        };
        let d = RenderOptions::default;
        assert!(err(RenderOptions { width: 10, ..d() }, None).contains("width"));
        assert!(
            err(
                RenderOptions {
                    margin_px: 500,
                    ..d()
                },
                None
            )
            .contains("margin_px")
        );
        assert!(err(RenderOptions { channel: 1, ..d() }, Some(&gm)).contains("channel"));
        let bad = RenderOptions {
            theta_range: Some((1.0, 1.0)),
            ..d()
        };
        assert!(err(bad, Some(&gm)).contains("theta_range"));
        let other = circle(90.0, 10.0);
        let g2 = Grid::for_track(&other, 10, 2, None).unwrap();
        let gm2 = GripMap::uniform(g2, 1.0).unwrap();
        assert!(err(d(), Some(&gm2)).contains("does not match"));
    }
}
