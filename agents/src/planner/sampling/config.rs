//! The planner's configuration, [`PlannerConfig`]: its defaults and validation.

use serde::{Deserialize, Serialize};

use griprace_env_core::error::{Error, Result};

/// Every parameter of the planner; the defaults are the reference's (those of all the shipped
/// experiments of the reference's sampling planner, see ARCHITECTURE.md, References) plus our
/// GripMap, collision and seam extensions, with one departure: the GripMap paper's soft grip
/// cost replaces the reference's hard friction filter (`friction_filter = false`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Planning horizon T [s].
    pub horizon: f64,
    /// Time points per candidate (including t = 0 and t = T).
    pub num_samples: usize,
    /// Longitudinal end speeds (the last one is the racing line's).
    pub v_samples: usize,
    /// Lateral end offsets (the last one is the racing line's).
    pub n_samples: usize,
    /// Also generate the raceline-relative set (doubling the candidates).
    pub relative_generation: bool,
    /// Relative longitudinal mode only when |ṡ_rl(0) − ṡ_0| / ṡ_rl(0) is below this.
    pub relative_threshold: f64,
    /// Distance kept between the car's side and the track edge [m].
    pub safety_distance: f64,
    /// Absolute margin added to the limits in the friction filter [m/s²].
    pub gg_abs_margin: f64,
    /// Curvature limit [1/m].
    pub kappa_max: f64,
    /// Lower bound of ṡ at the start of a cycle [m/s].
    pub s_dot_min: f64,
    /// Upper bound of the end speeds [m/s].
    pub v_max: f64,
    /// The largest end speed is `v_end_factor · max(ṡ_0, ṡ_rl(T))` (capped by `v_max`).
    pub v_end_factor: f64,
    /// Weight of the speed deviation from the racing line.
    pub w_v: f64,
    /// Weight of the lateral deviation from the racing line [1/m²].
    pub w_n: f64,
    /// Weight of the opponent proximity cost.
    pub w_p: f64,
    /// Longitudinal decay of the proximity cost [1/m²].
    pub k_s: f64,
    /// Lateral decay of the proximity cost [1/m²].
    pub k_n: f64,
    /// Weight of the grip-overuse cost `J_grip = w_grip · Σ max(0, u − 1) Δt`, the paper's
    /// soft constraint (Werner et al., GripMap: the acceleration checks move "from a
    /// strict feasibility filter to a soft-constraint term in the cost function"). `u` is the
    /// θ-scaled utilisation of `utilisation_diamond`: the tyre diamond
    /// `((|ã_x|/θ|a_x,min|)^p + (|ã_y|/θ a_y,max)^p)^{1/p}` and the drive limit
    /// `ã_x/θ a_x,max`, whichever is larger. The penalty is linear in the excess (an exact
    /// penalty: a candidate within the limits wins unless the other terms gain more than
    /// `w_grip` per unit of overuse-seconds; a quadratic one would make small excesses nearly
    /// free). The default comes from a sweep, see docs/planner.md.
    pub w_grip: f64,
    /// Drop candidates that exceed the θ-scaled limits plus `gg_abs_margin` anywhere (the
    /// reference planner's hard friction filter instead of the paper's soft cost; soft in the
    /// fallback sense: if none passes, the least-violating one survives). Off by default.
    pub friction_filter: bool,
    /// The reference's 2D friction check (ã = a, g̃ = g) instead of the 3D apparent accelerations.
    pub friction_2d: bool,
    /// Drop candidates whose footprint overlaps a predicted opponent's (soft: the one with the
    /// fewest overlapping samples survives).
    pub collision_check: bool,
    /// Extra clearance of the collision check, per direction [m].
    pub collision_margin: f64,
    /// Evaluate the candidates on rayon's pool (for larger samplings; off: one thread).
    pub parallel: bool,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            horizon: 3.0,
            num_samples: 30,
            v_samples: 40,
            n_samples: 15,
            relative_generation: true,
            relative_threshold: 0.3,
            safety_distance: 0.2,
            gg_abs_margin: 0.8,
            kappa_max: 0.1,
            s_dot_min: 1.0,
            v_max: 90.0,
            v_end_factor: 1.2,
            w_v: 100.0,
            w_n: 0.1,
            w_p: 5000.0,
            k_s: 0.015,
            k_n: 0.5,
            w_grip: 10000.0,
            friction_filter: false,
            friction_2d: false,
            collision_check: true,
            collision_margin: 0.3,
            parallel: false,
        }
    }
}

impl PlannerConfig {
    /// Checks every field; the message names it and its range.
    pub fn validate(&self) -> Result<()> {
        let checks: [(&str, f64, f64, f64); 15] = [
            ("planner.horizon", self.horizon, 0.1, 30.0),
            (
                "planner.relative_threshold",
                self.relative_threshold,
                0.0,
                10.0,
            ),
            ("planner.safety_distance", self.safety_distance, 0.0, 10.0),
            ("planner.gg_abs_margin", self.gg_abs_margin, 0.0, 50.0),
            ("planner.kappa_max", self.kappa_max, 1e-4, 10.0),
            ("planner.s_dot_min", self.s_dot_min, 0.01, 100.0),
            ("planner.v_max", self.v_max, 1.0, 200.0),
            ("planner.v_end_factor", self.v_end_factor, 1.0, 3.0),
            ("planner.w_v", self.w_v, 0.0, 1e9),
            ("planner.w_n", self.w_n, 0.0, 1e9),
            ("planner.w_p", self.w_p, 0.0, 1e9),
            ("planner.k_s", self.k_s, 0.0, 1e3),
            ("planner.k_n", self.k_n, 0.0, 1e3),
            ("planner.w_grip", self.w_grip, 0.0, 1e12),
            ("planner.collision_margin", self.collision_margin, 0.0, 20.0),
        ];
        for (name, v, lo, hi) in checks {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(Error::invalid(format!(
                    "{name} = {v} must lie in [{lo}, {hi}]"
                )));
            }
        }
        let counts = [
            ("planner.num_samples", self.num_samples, 2, 1000),
            ("planner.v_samples", self.v_samples, 2, 1000),
            ("planner.n_samples", self.n_samples, 2, 1000),
        ];
        for (name, v, lo, hi) in counts {
            if !(lo..=hi).contains(&v) {
                return Err(Error::invalid(format!(
                    "{name} = {v} must lie in [{lo}, {hi}]"
                )));
            }
        }
        Ok(())
    }

    /// Number of candidates per cycle.
    pub fn candidates(&self) -> usize {
        let sets = if self.relative_generation { 2 } else { 1 };
        sets * self.v_samples * self.n_samples
    }
}
