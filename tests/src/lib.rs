//! Cross-crate and CLI end-to-end tests of cpnav live in `tests/`.
