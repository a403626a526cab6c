//! placeholder replaced below
#![expect(missing_docs, reason = "criterion generates the entry point")]
fn main() {}
