//! g-g-g-v limits: the velocity-frame tables (polar ρ(α) and diamond), their look-up over
//! (V, g̃), apparent accelerations on the 3D ribbon, utilisation, and the generation of the
//! tables from vehicle parameters.

pub mod generate;
