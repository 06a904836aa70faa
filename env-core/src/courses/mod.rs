//! Painted lines (courses).
