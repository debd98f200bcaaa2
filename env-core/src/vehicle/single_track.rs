//! The dynamic single-track car with Pacejka tyres (`vehicle-dynamics.md` §3–5).
