//! Empty: cargo resolves `[build-dependencies]` (the host features this crate unifies) only
//! for a package that has a build script.

fn main() {}
