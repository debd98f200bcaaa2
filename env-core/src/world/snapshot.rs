//! Snapshot and restore of the whole world state.
