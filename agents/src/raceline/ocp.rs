//! The minimum-lap-time OCP.
