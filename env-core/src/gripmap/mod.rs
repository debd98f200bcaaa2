//! The GripMap: a dense Frenet grid of grip scaling factors θ_ij.

/// A GripMap (placeholder while the module is written).
#[derive(Debug, Clone)]
pub struct GripMap;
