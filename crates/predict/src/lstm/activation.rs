//! The element-wise half of an LSTM cell step in explicit SIMD (pulp), the same operations on
//! every instruction set.
//!
//! ```text
//! e^x        = 2^n * e^r,   n = round(x / ln 2),  r = x - n ln 2 in [-ln2/2, ln2/2]
//!              e^r = 1 + r + r^2 P(r), P the degree-5 minimax polynomial of Cephes' expf
//!              (relative error about 1e-7), x clamped to [-40, 40]
//! with a = e^-i, b = e^-f, g' = e^-2g, o' = e^-o:
//! c' = sigmoid(f) c + sigmoid(i) tanh(g) = c / (1 + b) + (1 - g') / ((1 + a)(1 + g'))
//! h' = sigmoid(o) tanh(c')               = (1 - c'') / ((1 + o')(1 + c'')),  c'' = e^-2c'
//! ```
//!
//! Three divisions and five exponentials per unit instead of five of each; the clamp keeps
//! every product of two `1 + e^x` below `f32::MAX` while moving `sigmoid` by less than 5e-18.
//! Every step is a fused multiply-add, an IEEE add/mul/div or integer bit arithmetic, so the
//! AVX2 lanes and the scalar tail (and a CPU without AVX2) give the same bits.
//!
//! Accuracy (tested below against `f64`): `exp` within 4 ulp relative; the cell's `c'` and `h'`
//! within 1e-6 absolute of the textbook formula, far below what the 1e-5 m agreement with the
//! reference implementation needs.

use pulp::Simd;

/// `ln 2` split into a part with few mantissa bits (so `n * LN2_HI` is exact) and the rest.
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
/// `1.5 * 2^23`: adding and subtracting it rounds an `f32` of magnitude < 2^22 to an integer.
const ROUND: f32 = 12_582_912.0;
/// The exponentials' arguments are clamped to `[-CLAMP, CLAMP]`.
const CLAMP: f32 = 40.0;
/// Cephes `expf`: `e^r = 1 + r + r^2 (P0 r^5 + ... + P5)` on `[-ln2/2, ln2/2]`.
const P: [f32; 6] = [
    1.987_569_1e-4,
    1.398_199_9e-3,
    8.333_452e-3,
    4.166_579_6e-2,
    1.666_666_5e-1,
    0.5,
];

/// `e^x` in every lane, `x` clamped to `[-40, 40]`.
#[inline(always)]
pub(crate) fn exp<S: Simd>(s: S, x: S::f32s) -> S::f32s {
    let x = s.min_f32s(s.max_f32s(x, s.splat_f32s(-CLAMP)), s.splat_f32s(CLAMP));
    // t's low mantissa bits hold the integer n (t = 1.5 * 2^23 + n exactly)
    let t = s.mul_add_f32s(
        x,
        s.splat_f32s(std::f32::consts::LOG2_E),
        s.splat_f32s(ROUND),
    );
    let n = s.sub_f32s(t, s.splat_f32s(ROUND));
    let r = s.mul_add_f32s(n, s.splat_f32s(-LN2_HI), x);
    let r = s.mul_add_f32s(n, s.splat_f32s(-LN2_LO), r);
    let mut p = s.splat_f32s(P[0]);
    for &coef in &P[1..] {
        p = s.mul_add_f32s(p, r, s.splat_f32s(coef));
    }
    let er = s.add_f32s(s.mul_add_f32s(p, s.mul_f32s(r, r), r), s.splat_f32s(1.0));
    // 2^n, n in [-58, 58]: the biased exponent field (n + 127) << 23 from t's bits with
    // integer arithmetic
    let biased = s.sub_u32s(
        s.transmute_u32s_f32s(t),
        s.splat_u32s(ROUND.to_bits() - 127),
    );
    let scale = s.transmute_f32s_u32s(s.wrapping_dyn_shl_u32s(biased, s.splat_u32s(23)));
    s.mul_f32s(er, scale)
}

/// The first half of a unit's step: the gates `i f g o` and the old cell state `c` give the
/// new cell state `c'` and `1 + e^-o`.
#[inline(always)]
fn cell_state<S: Simd>(
    s: S,
    i: S::f32s,
    f: S::f32s,
    g: S::f32s,
    o: S::f32s,
    c: S::f32s,
) -> (S::f32s, S::f32s) {
    let one = s.splat_f32s(1.0);
    let a = s.add_f32s(one, exp(s, s.neg_f32s(i)));
    let b = s.add_f32s(one, exp(s, s.neg_f32s(f)));
    let eg = exp(s, s.mul_f32s(g, s.splat_f32s(-2.0)));
    let eo = s.add_f32s(one, exp(s, s.neg_f32s(o)));
    let c_new = s.add_f32s(
        s.div_f32s(c, b),
        s.div_f32s(s.sub_f32s(one, eg), s.mul_f32s(a, s.add_f32s(one, eg))),
    );
    (c_new, eo)
}

/// The second half: `h' = sigmoid(o) tanh(c')` from `c'` and `1 + e^-o`.
#[inline(always)]
fn hidden_state<S: Simd>(s: S, c_new: S::f32s, eo: S::f32s) -> S::f32s {
    let one = s.splat_f32s(1.0);
    let ec = exp(s, s.mul_f32s(c_new, s.splat_f32s(-2.0)));
    s.div_f32s(s.sub_f32s(one, ec), s.mul_f32s(eo, s.add_f32s(one, ec)))
}

/// One unit of a cell step: the gates `i f g o` and the old cell state `c` give the new cell
/// state and the new hidden state `(c', h')`.
#[cfg(test)]
fn cell<S: Simd>(
    s: S,
    i: S::f32s,
    f: S::f32s,
    g: S::f32s,
    o: S::f32s,
    c: S::f32s,
) -> (S::f32s, S::f32s) {
    let (c_new, eo) = cell_state(s, i, f, g, o, c);
    (c_new, hidden_state(s, c_new, eo))
}

/// The element-wise half of a cell step for every pedestrian's column: `gates` holds `[i f g
/// o]` (`4H` per column), `c` the cell state (`H` per column), `z` the `[x; h]` column (`E + H`
/// per column) whose `h` rows are overwritten. A [`pulp::WithSimd`], compiled once per
/// instruction set and dispatched at run time.
pub(crate) struct CellStep<'a> {
    pub(crate) gates: &'a [f32],
    pub(crate) c: &'a mut [f32],
    pub(crate) z: &'a mut [f32],
    pub(crate) embed: usize,
    pub(crate) hidden: usize,
}

impl pulp::WithSimd for CellStep<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) {
        let (e, h) = (self.embed, self.hidden);
        for ((gates, c), zc) in self
            .gates
            .chunks_exact(4 * h)
            .zip(self.c.chunks_exact_mut(h))
            .zip(self.z.chunks_exact_mut(e + h))
        {
            let hidden = &mut zc[e..];
            let (i, rest) = gates.split_at(h);
            let (f, rest) = rest.split_at(h);
            let (g, o) = rest.split_at(h);
            let (iv, it) = S::as_simd_f32s(i);
            let (fv, ft) = S::as_simd_f32s(f);
            let (gv, gt) = S::as_simd_f32s(g);
            let (ov, ot) = S::as_simd_f32s(o);
            let (cv, ct) = S::as_mut_simd_f32s(c);
            let (hv, ht) = S::as_mut_simd_f32s(hidden);
            // two passes over the column, so that consecutive units' long dependency chains
            // (exponentials, then divisions, then the exponential of c') overlap: c' and
            // 1 + e^-o (parked in the h rows) first, then h'
            for (((((ck, hk), ik), fk), gk), ok) in cv
                .chunks_mut(2)
                .zip(hv.chunks_mut(2))
                .zip(iv.chunks(2))
                .zip(fv.chunks(2))
                .zip(gv.chunks(2))
                .zip(ov.chunks(2))
            {
                // two vectors at a time, written out, for instruction-level parallelism
                if let ([c0, c1], [h0, h1], [i0, i1], [f0, f1], [g0, g1], [o0, o1]) =
                    (&mut *ck, &mut *hk, ik, fk, gk, ok)
                {
                    let (a, b) = (
                        cell_state(s, *i0, *f0, *g0, *o0, *c0),
                        cell_state(s, *i1, *f1, *g1, *o1, *c1),
                    );
                    (*c0, *h0, *c1, *h1) = (a.0, a.1, b.0, b.1);
                } else {
                    for (((((c, h), &i), &f), &g), &o) in
                        ck.iter_mut().zip(hk).zip(ik).zip(fk).zip(gk).zip(ok)
                    {
                        (*c, *h) = cell_state(s, i, f, g, o, *c);
                    }
                }
            }
            for (hk, ck) in hv.chunks_mut(4).zip(cv.chunks(4)) {
                if let ([h0, h1, h2, h3], [c0, c1, c2, c3]) = (&mut *hk, ck) {
                    (*h0, *h1, *h2, *h3) = (
                        hidden_state(s, *c0, *h0),
                        hidden_state(s, *c1, *h1),
                        hidden_state(s, *c2, *h2),
                        hidden_state(s, *c3, *h3),
                    );
                } else {
                    for (h, &c) in hk.iter_mut().zip(ck) {
                        *h = hidden_state(s, c, *h);
                    }
                }
            }
            // the rest of a column that is not a whole vector: the same operations, one lane
            let one = pulp::Scalar::new();
            for (((((ck, hk), &ik), &fk), &gk), &ok) in
                ct.iter_mut().zip(ht).zip(it).zip(ft).zip(gt).zip(ot)
            {
                let (c_new, eo) = cell_state(one, ik, fk, gk, ok, *ck);
                (*ck, *hk) = (c_new, hidden_state(one, c_new, eo));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pulp::Scalar;
    use rand::rngs::ChaCha8Rng;
    use rand::{RngExt, SeedableRng};

    fn grid() -> impl Iterator<Item = f32> {
        (-300_000..=300_000).map(|i| i as f32 * 1e-4)
    }

    fn exp1(x: f32) -> f32 {
        exp(Scalar::new(), x)
    }

    #[test]
    fn exp_is_within_a_few_ulp_of_std() {
        let mut worst = 0.0f64;
        for x in grid() {
            let want = f64::from(x).exp();
            let got = f64::from(exp1(x));
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 4.0 * f64::from(f32::EPSILON), "worst {worst:e}");
        // clamped ends stay finite and positive
        assert!(exp1(-1e9) > 0.0 && exp1(1e9).is_finite());
        assert!(exp1(f32::NEG_INFINITY) > 0.0 && exp1(f32::INFINITY).is_finite());
        assert_eq!(exp1(0.0), 1.0);
    }

    /// The textbook cell in `f64`.
    fn reference(i: f32, f: f32, g: f32, o: f32, c: f32) -> (f64, f64) {
        let sig = |x: f32| 1.0 / (1.0 + (-f64::from(x)).exp());
        let c_new = sig(f) * f64::from(c) + sig(i) * f64::from(g).tanh();
        (c_new, sig(o) * c_new.tanh())
    }

    fn random_gates(n: usize, spread: f32) -> Vec<[f32; 5]> {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        (0..n)
            .map(|_| std::array::from_fn(|_| rng.random_range(-spread..spread)))
            .collect()
    }

    #[test]
    fn cell_matches_the_textbook_formula() {
        let mut worst = 0.0f64;
        for spread in [0.5f32, 4.0, 30.0, 200.0] {
            for [i, f, g, o, c] in random_gates(20_000, spread) {
                let c = c.clamp(-20.0, 20.0);
                let (cn, hn) = cell(Scalar::new(), i, f, g, o, c);
                let (wc, wh) = reference(i, f, g, o, c);
                worst = worst
                    .max((f64::from(cn) - wc).abs() / wc.abs().max(1.0))
                    .max((f64::from(hn) - wh).abs());
            }
        }
        assert!(worst < 1e-6, "worst {worst:e}");
        // saturated gates stay finite and inside the ranges of sigmoid and tanh
        let (cn, hn) = cell(Scalar::new(), 1e30, -1e30, 1e30, 1e30, 3.0);
        assert_eq!(cn, 1.0);
        assert!((f64::from(hn) - 1.0f64.tanh()).abs() < 1e-6, "{hn}");
        let (cn, hn) = cell(
            Scalar::new(),
            f32::INFINITY,
            f32::INFINITY,
            -1e30,
            -1e30,
            0.0,
        );
        assert!((cn + 1.0).abs() < 1e-6 && hn.abs() < 1e-6, "{cn} {hn}");
    }

    #[test]
    fn dispatched_simd_gives_the_scalar_bits() {
        let (e, h) = (3usize, 13usize); // 13 = one AVX2 vector and a tail of 5
        let cols = 4;
        let rows = random_gates(cols * 4 * h, 6.0);
        let gates: Vec<f32> = rows.iter().map(|r| r[0]).collect();
        let c0: Vec<f32> = rows.iter().take(cols * h).map(|r| r[1]).collect();
        let mut c = c0.clone();
        let mut z = vec![0.5f32; cols * (e + h)];
        pulp::Arch::new().dispatch(CellStep {
            gates: &gates,
            c: &mut c,
            z: &mut z,
            embed: e,
            hidden: h,
        });
        for col in 0..cols {
            for k in 0..h {
                let gi = |q: usize| gates[col * 4 * h + q * h + k];
                let (cn, hn) = cell(Scalar::new(), gi(0), gi(1), gi(2), gi(3), c0[col * h + k]);
                assert_eq!(c[col * h + k].to_bits(), cn.to_bits(), "c col {col} k {k}");
                assert_eq!(
                    z[col * (e + h) + e + k].to_bits(),
                    hn.to_bits(),
                    "h {col} {k}"
                );
            }
            // the input rows of z are untouched
            assert!(
                z[col * (e + h)..col * (e + h) + e]
                    .iter()
                    .all(|&x| x == 0.5)
            );
        }
    }
}
