//! Bridge to the core renderer (`griprace_env_core::render`).

use std::path::Path;

use griprace_env_core::Result;
use griprace_env_core::gripmap::GripMap;
use griprace_env_core::render::{self, RenderOptions};
use griprace_env_core::track::Track;

/// Writes the top-down picture of `track` (coloured by `gm`) to `path` as PNG.
pub fn save_png(
    track: &Track,
    gm: Option<&GripMap>,
    width: u32,
    height: u32,
    channel: usize,
    theta_range: Option<(f64, f64)>,
    path: &Path,
) -> Result<()> {
    let opts = RenderOptions {
        width,
        height,
        channel,
        theta_range,
        ..RenderOptions::default()
    };
    render::save_png(track, gm, &opts, path)
}
