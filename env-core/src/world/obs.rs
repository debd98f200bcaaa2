//! Observations written into caller-provided buffers.
