//! The reference CSV layout of racelines.
