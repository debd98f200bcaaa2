//! Memory of a GripMap versus Cartesian friction maps of the same resolution.
//!
//! The Cartesian grids use square cells whose side is the geometric mean of the Frenet cell
//! size, `c = √(Δs·Δn)`, so that a Cartesian cell has the same area as a Frenet cell (the same
//! spatial resolution in cells per square metre). Two Cartesian layouts are counted:
//!
//! * **bounding box**: a dense raster over the xy bounding box of the track, 8 B (one `f64`)
//!   per cell and channel;
//! * **track cells only**, stored like Christ et al. (2021): for every cell the track covers,
//!   `x, y` as `f64` and θ as `f64` per channel (24 B for one channel), plus a k-d tree index,
//!   estimated as a `u32` item id per point and one `f64` split value per leaf of 32 points.
//!
//! Covered cells are found by rasterising the ribbon: `P(s, n)` is sampled every `c/3` along s
//! and across `n ∈ [w_right(s), w_left(s)]` and every cell hit is counted once (see
//! [`covered_cells`]). The GripMap itself takes `frenet_bytes = n_channels · s_dim · N · 8`.
//! `saving = 1 − frenet_bytes / cartesian_bytes`.

use std::collections::HashMap;

use super::GripMap;
use crate::track::Track;

/// The memory comparison returned by [`GripMap::memory_report`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MemoryReport {
    /// Side of the square Cartesian cells, `√(Δs·Δn)` \[m\].
    pub cell_size_m: f64,
    /// Cells of the GripMap per channel, `s_dim · N`.
    pub frenet_cells: usize,
    /// Bytes of the GripMap values, `n_channels · s_dim · N · 8`.
    pub frenet_bytes: usize,
    /// Cells of the dense Cartesian raster over the track's bounding box.
    pub cartesian_bbox_cells: usize,
    /// Bytes of that raster (8 B per cell and channel).
    pub cartesian_bbox_bytes: usize,
    /// Cartesian cells covered by the track surface.
    pub cartesian_track_cells: usize,
    /// Bytes of the covered cells stored as `(x, y, θ…)` plus the k-d tree index.
    pub cartesian_track_bytes: usize,
    /// `1 − frenet_bytes / cartesian_bbox_bytes`.
    pub saving_vs_bbox: f64,
    /// `1 − frenet_bytes / cartesian_track_bytes`.
    pub saving_vs_track: f64,
    /// GripMap cells whose centre lies between the track edges (the rest of the band lies
    /// off the track where it is narrower than `w_max`).
    pub frenet_track_cells: usize,
}

/// One Cartesian cell covered by the track: integer cell coordinates and the Frenet coordinates
/// of the first ribbon sample that fell into it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoveredCell {
    /// Cell column, `⌊x / c⌋`.
    pub ix: i64,
    /// Cell row, `⌊y / c⌋`.
    pub iy: i64,
    /// s of a ribbon point inside the cell \[m\].
    pub s: f64,
    /// n of that point \[m\].
    pub n: f64,
}

impl CoveredCell {
    /// Centre of the cell in world xy for cell size `c`.
    pub fn center(&self, c: f64) -> [f64; 2] {
        [(self.ix as f64 + 0.5) * c, (self.iy as f64 + 0.5) * c]
    }
}

/// The Cartesian cells of side `cell` \[m\] covered by the track surface (xy projection), in the
/// order they are first hit, together with the xy bounding box `[x_min, y_min, x_max, y_max]`
/// of the ribbon. Returns nothing when `cell` is not finite and > 0.
pub fn covered_cells(track: &Track, cell: f64) -> (Vec<CoveredCell>, [f64; 4]) {
    let mut bbox = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    if !(cell.is_finite() && cell > 0.0) {
        return (Vec::new(), bbox);
    }
    let step = cell / 3.0;
    let l = track.length();
    let ns = (l / step).ceil().max(1.0) as usize;
    let mut seen: HashMap<(i64, i64), usize> = HashMap::new();
    let mut cells = Vec::new();
    for k in 0..ns {
        let s = k as f64 * (l / ns as f64);
        let (p, [_, nh, _]) = track.point_frame(s);
        let (wr, wl) = (track.w_right(s), track.w_left(s));
        let m = ((wl - wr) / step).ceil().max(1.0) as usize;
        for q in 0..=m {
            let n = wr + (wl - wr) * (q as f64 / m as f64);
            let (x, y) = (p[0] + n * nh[0], p[1] + n * nh[1]);
            bbox = [
                bbox[0].min(x),
                bbox[1].min(y),
                bbox[2].max(x),
                bbox[3].max(y),
            ];
            let key = ((x / cell).floor() as i64, (y / cell).floor() as i64);
            seen.entry(key).or_insert_with(|| {
                cells.push(CoveredCell {
                    ix: key.0,
                    iy: key.1,
                    s,
                    n,
                });
                cells.len() - 1
            });
        }
    }
    (cells, bbox)
}

pub(super) fn report(gm: &GripMap, track: &Track) -> MemoryReport {
    let g = gm.grid();
    let ch = gm.n_channels();
    let c = (g.ds() * g.dn()).sqrt();
    let (cells, bbox) = covered_cells(track, c);
    let bbox_cells = if cells.is_empty() {
        0
    } else {
        let nx = (bbox[2] / c).floor() as i64 - (bbox[0] / c).floor() as i64 + 1;
        let ny = (bbox[3] / c).floor() as i64 - (bbox[1] / c).floor() as i64 + 1;
        (nx.max(0) as usize).saturating_mul(ny.max(0) as usize)
    };
    let frenet_cells = g.n_cells();
    let frenet_bytes = ch * frenet_cells * 8;
    let bbox_bytes = bbox_cells.saturating_mul(8 * ch);
    let nt = cells.len();
    let track_bytes = nt * (16 + 8 * ch) + 4 * nt + 8 * nt.div_ceil(32);
    let saving = |b: usize| {
        if b == 0 {
            0.0
        } else {
            1.0 - frenet_bytes as f64 / b as f64
        }
    };
    let mut frenet_track_cells = 0;
    for i in 0..g.s_dim {
        let (s, _) = g.cell_center(i, 0);
        let (wr, wl) = (track.w_right(s), track.w_left(s));
        frenet_track_cells += (0..g.n_lat())
            .filter(|&j| {
                let n = g.cell_center(i, j).1;
                n >= wr && n <= wl
            })
            .count();
    }
    MemoryReport {
        cell_size_m: c,
        frenet_cells,
        frenet_bytes,
        cartesian_bbox_cells: bbox_cells,
        cartesian_bbox_bytes: bbox_bytes,
        cartesian_track_cells: nt,
        cartesian_track_bytes: track_bytes,
        saving_vs_bbox: saving(bbox_bytes),
        saving_vs_track: saving(track_bytes),
        frenet_track_cells,
    }
}
