//! Kept for the figure code that names `crate::meta::workspace_root`: the one definition is
//! [`crate::results::workspace_root`].

#[cfg(test)]
pub use crate::results::workspace_root;
