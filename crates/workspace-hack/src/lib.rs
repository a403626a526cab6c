//! No code. Depending on this crate gives shared dependencies the features that
//! `cargo test --workspace` gives them, so that `cargo run -p xtask` and the Python wheel reuse
//! the test build's compiled dependencies instead of building the tree again (see Cargo.toml).
