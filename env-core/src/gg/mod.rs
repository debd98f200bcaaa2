//! g-g-g-v limits: the velocity-frame tables (polar ρ(α) and diamond), their look-up over
//! (V, g̃), apparent accelerations on the 3D ribbon, utilisation, and the generation of the
//! tables from vehicle parameters.
//!
//! * [`GgTables`]: the raw tables (`tum-methods.md` §3.5), loaded from / saved to `.npy`
//!   ([`npy`]), with [`GgTables::repair`] for the known a_x,max outliers;
//! * [`GgLookup`]: the padded, margin-scaled look-up (§3.6);
//! * [`apparent_accelerations`]: ã_x, ã_y, g̃ on the ribbon (§2.2);
//! * [`utilisation_diamond`], [`utilisation_polar`]: η of `vehicle-dynamics.md` §5.1.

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
