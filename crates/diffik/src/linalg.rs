//! Pseudo-inverses (SVD and closed forms), damped least squares with fixed,
//! adaptive and selective damping, weighted inverses and null-space projection.
