//! Branch-free `f32` activations for the LSTM forward pass, written so the compiler vectorises
//! them over a whole gate block (the standard library's `exp`/`tanh` are scalar calls).
//!
//! ```text
//! exp(x)     = 2^n * e^r,   n = round(x / ln 2),  r = x - n ln 2 in [-ln2/2, ln2/2]
//!              e^r by its Taylor polynomial of degree 7 (truncation < 2e-9 relative)
//! sigmoid(x) = 1 / (1 + exp(-x))
//! tanh(x)    = 2 sigmoid(2x) - 1
//! ```
//!
//! Accuracy (tested below against the standard library over [-30, 30]): `exp` within 4 ulp
//! relative; `sigmoid` and `tanh` within 3e-7 absolute, far below what the 1e-5 m agreement
//! with the reference implementation needs.

/// `ln 2` split into a part with few mantissa bits (so `n * LN2_HI` is exact) and the rest.
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
/// `1.5 * 2^23`: adding and subtracting it rounds an `f32` of magnitude < 2^22 to an integer.
const ROUND: f32 = 12_582_912.0;

/// `e^x` for `x` clamped to `[-87, 88]` (the range of normal `f32` results).
#[inline(always)]
pub(crate) fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    // t's low mantissa bits hold the integer n (t = 1.5 * 2^23 + n exactly)
    let t = x * std::f32::consts::LOG2_E + ROUND;
    let n = t - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // Horner form of sum_{k=0..7} r^k / k!
    let p = 1.0
        + r * (1.0
            + r * (1.0 / 2.0
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // 2^n with n in [-126, 127]: the biased exponent field alone, taken from t's bits with
    // integer arithmetic (a float-to-int `as` cast is a scalar saturating conversion and stops
    // the loop from vectorising)
    let scale = f32::from_bits(
        t.to_bits()
            .wrapping_sub(ROUND.to_bits())
            .wrapping_add(127)
            .wrapping_shl(23),
    );
    p * scale
}

/// The logistic function.
#[inline(always)]
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// The hyperbolic tangent.
#[inline(always)]
pub(crate) fn tanh(x: f32) -> f32 {
    2.0 * sigmoid(2.0 * x) - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> impl Iterator<Item = f32> {
        (-300_000..=300_000).map(|i| i as f32 * 1e-4)
    }

    #[test]
    fn exp_is_within_a_few_ulp_of_std() {
        let mut worst = 0.0f64;
        for x in grid() {
            let want = f64::from(x).exp();
            let got = f64::from(exp(x));
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 4.0 * f64::from(f32::EPSILON), "worst {worst:e}");
        // clamped ends stay finite and positive
        assert!(exp(-1e9) > 0.0 && exp(1e9).is_finite());
        assert_eq!(exp(0.0), 1.0);
    }

    #[test]
    fn sigmoid_and_tanh_match_std_closely() {
        let (mut ws, mut wt) = (0.0f64, 0.0f64);
        for x in grid() {
            let xd = f64::from(x);
            ws = ws.max((f64::from(sigmoid(x)) - 1.0 / (1.0 + (-xd).exp())).abs());
            wt = wt.max((f64::from(tanh(x)) - xd.tanh()).abs());
        }
        assert!(ws < 3e-7, "sigmoid worst {ws:e}");
        assert!(wt < 3e-7, "tanh worst {wt:e}");
        assert!(tanh(-100.0) >= -1.0 && tanh(100.0) <= 1.0);
        assert!(sigmoid(f32::NEG_INFINITY) >= 0.0 && sigmoid(f32::INFINITY) <= 1.0);
    }
}
