//! Generation of the g-g-g-v tables from vehicle parameters (quasi-steady double track).
