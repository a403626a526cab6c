//! An automatic block length from the scores' estimated serial dependence.
//!
//! The block-permutation test keeps dependence inside blocks; blocks much shorter than the
//! dependence make it liberal (crate docs: size 0.147 at `L = 20` for AR(1), phi = 0.8, at
//! level 0.1). [`politis_white_block_length`] is the automatic choice of Politis and White
//! (2004, with the correction of Patton, Politis and White 2009) for the circular block
//! bootstrap:
//!
//! ```text
//! R(k)   = (1/n) sum_t (x_t - xbar)(x_{t+k} - xbar),   rho(k) = R(k) / R(0)
//! m      = smallest m with |rho(m + j)| < 2 sqrt(log10(n) / n) for j = 1..K_n,
//!          K_n = max(5, ceil(sqrt(log10 n)));   M = 2 m  (at most ceil(sqrt n) + K_n)
//! lambda = flat-top window: 1 on |s| <= 1/2, 2 (1 - |s|) on 1/2 < |s| <= 1
//! G      = sum_{|k| <= M} lambda(k/M) |k| R(k),   g0 = sum_{|k| <= M} lambda(k/M) R(k)
//! b      = (2 G^2 / ((4/3) g0^2))^{1/3} n^{1/3}
//! ```
//!
//! [`automatic_block_length`] scales that by [`BLOCK_LENGTH_FACTOR`] and keeps it in
//! `1..=n/4`, so at least four blocks are shuffled. For i.i.d. scores it is usually 1 or 2. The
//! bootstrap-optimal length is a compromise: every block edge breaks the dependence, so longer
//! blocks make the test less liberal, but fewer blocks leave the permutation little to shuffle
//! (see `docs/exchangeability.md` for the measured size and power).

use crate::error::ExchangeabilityError;

/// The fewest scores [`politis_white_block_length`] estimates a length from.
pub const MIN_BLOCK_LENGTH_SCORES: usize = 8;

/// The multiple of the Politis-White length that [`automatic_block_length`] returns.
pub const BLOCK_LENGTH_FACTOR: f64 = 1.0;

/// The Politis-White (2004/2009) block length of a series, before rounding (see the module
/// docs); 1 for a constant series.
///
/// # Errors
/// [`ExchangeabilityError::BlockLength`] for fewer than 8 values or a non-finite one.
pub fn politis_white_block_length(x: &[f64]) -> Result<f64, ExchangeabilityError> {
    let n = x.len();
    if n < MIN_BLOCK_LENGTH_SCORES {
        return Err(ExchangeabilityError::BlockLength {
            reason: "needs at least 8 scores",
            value: n as f64,
        });
    }
    if let Some(&v) = x.iter().find(|v| !v.is_finite()) {
        return Err(ExchangeabilityError::BlockLength {
            reason: "scores must be finite",
            value: v,
        });
    }
    // a constant series has no dependence to keep; tested exactly, since its float mean
    // can differ from the value by a rounding, which leaves every deviation equal and
    // non-zero and reads as perfect dependence (0.1 repeated 100 times gave 17)
    if x.iter().all(|&v| v == x[0]) {
        return Ok(1.0);
    }
    let nf = n as f64;
    let mean = x.iter().sum::<f64>() / nf;
    let dev: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let k_n = 5usize.max(nf.log10().sqrt().ceil() as usize);
    let m_max = (nf.sqrt().ceil() as usize + k_n).min(n - 1);
    let acov = |k: usize| -> f64 {
        dev[..n - k]
            .iter()
            .zip(&dev[k..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / nf
    };
    // R(k) for k <= last, computed as far as the search needs (O(n) each): the search
    // usually stops at a small m, so the work is O(n m) rather than O(n sqrt n)
    let last = (m_max + k_n).min(n - 1);
    let mut r: Vec<f64> = vec![acov(0)];
    let upto = |r: &mut Vec<f64>, k: usize| {
        while r.len() <= k.min(last) {
            r.push(acov(r.len()));
        }
    };
    if r[0] <= 0.0 {
        return Ok(1.0);
    }
    let bound = 2.0 * (nf.log10() / nf).sqrt();
    let mut m_hat = m_max;
    for m in 0..=m_max {
        upto(&mut r, m + k_n);
        let rho = |k: usize| r.get(k).map_or(0.0, |v| v / r[0]);
        if (1..=k_n).all(|j| rho(m + j).abs() < bound) {
            m_hat = m;
            break;
        }
    }
    let big_m = (2 * m_hat).clamp(1, m_max);
    upto(&mut r, big_m);
    let window = |s: f64| {
        let s = s.abs();
        if s <= 0.5 {
            1.0
        } else if s <= 1.0 {
            2.0 * (1.0 - s)
        } else {
            0.0
        }
    };
    let (mut g, mut g0) = (0.0, r[0]);
    for k in 1..=big_m {
        let w = window(k as f64 / big_m as f64);
        let rk = r.get(k).copied().unwrap_or(0.0);
        g += 2.0 * w * k as f64 * rk;
        g0 += 2.0 * w * rk;
    }
    if g0 <= 0.0 || g == 0.0 {
        return Ok(1.0);
    }
    let d = 4.0 / 3.0 * g0 * g0;
    Ok(((2.0 * g * g / d).cbrt() * nf.cbrt()).max(1.0))
}

/// The gate's automatic block length for scores `x` in time order:
/// `round(BLOCK_LENGTH_FACTOR * politis_white_block_length(x))`, kept in `1..=max(1, n/4)`.
///
/// # Errors
/// As [`politis_white_block_length`].
///
/// # Example
/// ```
/// use cpnav_exchangeability::automatic_block_length;
/// // a slowly varying (strongly dependent) series needs long blocks
/// let smooth: Vec<f64> = (0..400).map(|t| (t as f64 / 40.0).sin()).collect();
/// assert!(automatic_block_length(&smooth)? >= 10);
/// // no variation, no dependence: the shortest blocks
/// assert_eq!(automatic_block_length(&[0.5; 100])?, 1);
/// # Ok::<(), cpnav_exchangeability::ExchangeabilityError>(())
/// ```
pub fn automatic_block_length(x: &[f64]) -> Result<usize, ExchangeabilityError> {
    let b = politis_white_block_length(x)?;
    let cap = (x.len() / 4).max(1);
    Ok(((BLOCK_LENGTH_FACTOR * b).round() as usize).clamp(1, cap))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn ar1(phi: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
        let mut x = 0.0;
        (0..n + 100)
            .map(|_| {
                let e: f64 = rng.random_range(-1.0..1.0);
                x = phi * x + e;
                x
            })
            .skip(100)
            .collect()
    }

    #[test]
    fn grows_with_dependence_and_matches_the_ar1_theory() {
        // theory for AR(1): G = 2 phi / (1-phi)^2 s, g0 = (1+phi)/(1-phi) s (s = var) so
        // b = (2 G^2 / (4/3 g0^2))^(1/3) n^(1/3)
        let n = 2000;
        let theory = |phi: f64| {
            let g = 2.0 * phi / (1.0 - phi).powi(2);
            let g0 = (1.0 + phi) / (1.0 - phi);
            (2.0 * g * g / (4.0 / 3.0 * g0 * g0)).cbrt() * (n as f64).cbrt()
        };
        let mut last = 0.0;
        for phi in [0.0, 0.5, 0.8] {
            let b: f64 = (0..20)
                .map(|s| politis_white_block_length(&ar1(phi, n, s)).unwrap())
                .sum::<f64>()
                / 20.0;
            if phi > 0.0 {
                let t = theory(phi);
                assert!((b - t).abs() < 0.35 * t, "phi {phi}: {b} vs theory {t}");
            } else {
                assert!(b < 3.0, "iid: {b}");
                assert!(automatic_block_length(&ar1(0.0, n, 1)).unwrap() <= 4);
            }
            assert!(b > last);
            last = b;
        }
    }

    /// The module docs' formula with every autocovariance up to `M + K_n` computed up front.
    fn eager(x: &[f64]) -> f64 {
        let n = x.len();
        let nf = n as f64;
        let mean = x.iter().sum::<f64>() / nf;
        let r: Vec<f64> = (0..n)
            .map(|k| {
                (0..n - k)
                    .map(|t| (x[t] - mean) * (x[t + k] - mean))
                    .sum::<f64>()
                    / nf
            })
            .collect();
        let k_n = 5usize.max(nf.log10().sqrt().ceil() as usize);
        let m_max = (nf.sqrt().ceil() as usize + k_n).min(n - 1);
        let rho = |k: usize| if k < n { r[k] / r[0] } else { 0.0 };
        let bound = 2.0 * (nf.log10() / nf).sqrt();
        let m_hat = (0..=m_max)
            .find(|&m| (1..=k_n).all(|j| rho(m + j).abs() < bound))
            .unwrap_or(m_max);
        let big_m = (2 * m_hat).clamp(1, m_max);
        let lam = |s: f64| if s <= 0.5 { 1.0 } else { 2.0 * (1.0 - s) };
        let (mut g, mut g0) = (0.0, r[0]);
        for (k, rk) in r.iter().enumerate().take(big_m + 1).skip(1) {
            let w = lam(k as f64 / big_m as f64);
            g += 2.0 * w * k as f64 * rk;
            g0 += 2.0 * w * rk;
        }
        ((2.0 * g * g / (4.0 / 3.0 * g0 * g0)).cbrt() * nf.cbrt()).max(1.0)
    }

    #[test]
    fn the_lazy_autocovariances_give_the_eager_formula() {
        // from independent to strongly dependent, where the search runs to its end
        for (phi, n, seed) in [
            (0.0, 500, 1),
            (0.5, 800, 2),
            (0.9, 1500, 3),
            (0.99, 2000, 4),
        ] {
            let x = ar1(phi, n, seed);
            let (lazy, want) = (politis_white_block_length(&x).unwrap(), eager(&x));
            assert!(
                (lazy - want).abs() <= 1e-9 * want,
                "phi {phi}: {lazy} vs {want}"
            );
        }
    }

    #[test]
    fn bad_input_is_an_error_and_constants_are_one() {
        assert!(politis_white_block_length(&[1.0; 5]).is_err());
        assert!(
            politis_white_block_length(&[1.0, f64::NAN, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0]).is_err()
        );
        assert_eq!(politis_white_block_length(&[2.5; 50]).unwrap(), 1.0);
        assert_eq!(automatic_block_length(&[2.5; 50]).unwrap(), 1);
        // values whose float mean is not the value itself (0.1 * 100 / 100 != 0.1)
        for (v, n) in [(0.1, 100), (0.3, 400), (0.7, 1000)] {
            let x = vec![v; n];
            assert_ne!(x.iter().sum::<f64>() / n as f64, v, "{v} x {n}");
            assert_eq!(automatic_block_length(&x).unwrap(), 1, "{v} x {n}");
        }
    }
}
