//! Batches of independent worlds stepped in parallel with rayon.
