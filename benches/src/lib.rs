//! Criterion benchmarks live in `benches/`; run `cargo bench -p benches`.
#![forbid(unsafe_code)]
