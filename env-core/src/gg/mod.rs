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

/// The g-g-g-v tables generated once per process for the embedded AV21 (a 9 × 8 × 72 grid,
/// ≈ 0.8 s on two cores). Only a success is kept: an interrupted generation
/// ([`crate::cancel`]) is tried again by the next call.
pub fn av21_tables() -> crate::Result<Arc<GgTables>> {
    use crate::vehicle::{G, VehicleParams};
    use generate::{GenerateOptions, generate, linspace};
    static TABLES: OnceLock<Arc<GgTables>> = OnceLock::new();
    if let Some(t) = TABLES.get() {
        return Ok(t.clone());
    }
    let opts = GenerateOptions {
        v: linspace(10.0, 90.0, 9),
        g: linspace(0.5 * G, 3.5 * G, 8),
        n_alpha: 72,
        ..GenerateOptions::default()
    };
    let t = Arc::new(generate(&VehicleParams::av21(), &opts)?.to_tables()?);
    // Two threads may both have generated them: the first one's are kept (the same numbers).
    Ok(TABLES.get_or_init(|| t).clone())
}
