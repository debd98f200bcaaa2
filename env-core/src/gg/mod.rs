//! g-g-g-v limits: the velocity-frame tables (polar ρ(α) and diamond), their look-up over
//! (V, g̃), apparent accelerations on the 3D ribbon, utilisation, and the generation of the
//! tables from vehicle parameters.
//!
//! * [`GgTables`]: the raw tables (the layout of the reference's shipped AV21 tables, see
//!   ARCHITECTURE.md, References), loaded from / saved to `.npy`
//!   ([`npy`]), with [`GgTables::repair`] for the known a_x,max outliers;
//! * [`GgLookup`]: the padded, margin-scaled look-up (the reference's GGManager);
//! * [`apparent_accelerations`]: ã_x, ã_y, g̃ on the ribbon (Lovato & Massaro 2022);
//! * [`utilisation_diamond`], [`utilisation_polar`]: the tyre utilisation η against the
//!   θ-scaled limits (the GripMap paper's utilisation).

pub mod generate;

mod apparent;
mod lookup;
pub mod npy;
mod tables;
mod utilisation;

pub use apparent::{Apparent, apparent_accelerations};
pub use lookup::{Edge, GgLookup, PAD_G0};
pub use tables::{FILES, GgTables, Limits, REPAIR_DROP, REPAIR_TOL, Repair};
pub use utilisation::{utilisation_diamond, utilisation_polar};

use std::sync::{Arc, OnceLock};

/// Where [`av21_tables`]' bytes live, from the repository root (written by
/// `cargo run -p griprace-env-core --example av21_tables -- --write`).
pub const AV21_TABLES_PATH: &str = "env-core/src/gg/av21.ggt";

/// The embedded AV21's g-g-g-v tables (a 9 × 8 × 72 grid): the output of [`generate_av21`],
/// stored in the crate ([`GgTables::to_le_bytes`], 41 KB) so that no process spends the
/// generation's seconds on them; decoded once per process. A test checks them against the
/// generator bit for bit.
pub fn av21_tables() -> crate::Result<Arc<GgTables>> {
    static TABLES: OnceLock<Arc<GgTables>> = OnceLock::new();
    if let Some(t) = TABLES.get() {
        return Ok(t.clone());
    }
    let t = Arc::new(GgTables::from_le_bytes(
        include_bytes!("av21.ggt"),
        AV21_TABLES_PATH,
    )?);
    Ok(TABLES.get_or_init(|| t).clone())
}

/// Generates the embedded AV21's tables from [`crate::vehicle::VehicleParams::av21`]: speeds
/// 10–90 m/s (9), g̃ 0.5–3.5 g (8), 72 directions; about a second on two cores. Interruptible
/// ([`crate::cancel`]).
pub fn generate_av21() -> crate::Result<GgTables> {
    use crate::vehicle::{G, VehicleParams};
    use generate::{GenerateOptions, generate, linspace};
    let opts = GenerateOptions {
        v: linspace(10.0, 90.0, 9),
        g: linspace(0.5 * G, 3.5 * G, 8),
        n_alpha: 72,
        ..GenerateOptions::default()
    };
    generate(&VehicleParams::av21(), &opts)?.to_tables()
}
