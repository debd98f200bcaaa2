//! Trajectory logging of every car to a columnar file (numpy .npz).
