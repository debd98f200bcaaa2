//! The point-mass car (`vehicle-dynamics.md` §6).
