//! Top-down pictures of a track and its GripMap.
