//! Benchmarks of wheelgym. Run them with `cargo bench -p wheelgym-benches`; see `line_follow.rs`.
