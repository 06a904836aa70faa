//! wheelgym's cross-crate tests, one binary. Where new tests go:
//!
//! * `paper_*`: the paper's analytic results (equilibria, eigenvalues, determinants, critical
//!   parameters), with the digest's corrections, checked against our models.
