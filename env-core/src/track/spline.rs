//! Periodic cubic spline through closed point sequences.
