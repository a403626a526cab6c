//! The trajectory-level union bound (paper Theorem 1).
//!
//! If each step `t` of a trajectory is safe with marginal probability at least `c_t`, Boole's
//! inequality bounds the probability of any violation along it:
//!
//! ```text
//! P( some step unsafe ) <= min(1, sum_t (1 - c_t))
//! ```

/// `min(1, sum (1 - c_t))` over the per-step confidences (each clamped into [0, 1]; a NaN
/// confidence counts as 0, the worst case).
///
/// # Example
/// ```
/// use cpnav_conformal::union_bound;
/// assert!((union_bound([0.99, 0.98, 0.97]) - 0.06).abs() < 1e-12);
/// assert_eq!(union_bound([0.5, 0.4]), 1.0);
/// assert_eq!(union_bound(std::iter::empty::<f64>()), 0.0);
/// // an empty sum is +0, not the -0 of `Iterator::sum` (which JSON would print as -0.0)
/// assert!(union_bound(std::iter::empty::<f64>()).is_sign_positive());
/// ```
pub fn union_bound<I: IntoIterator<Item = f64>>(confidences: I) -> f64 {
    let total: f64 = confidences
        .into_iter()
        .map(|c| {
            if c.is_nan() {
                1.0
            } else {
                1.0 - c.clamp(0.0, 1.0)
            }
        })
        .sum();
    // `sum` of nothing is -0.0; adding +0.0 makes it +0.0 and changes nothing else
    (total + 0.0).min(1.0)
}
