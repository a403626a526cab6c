//! A sum of non-negative terms that does not overflow, for the means the reports print.

/// The sum of finite non-negative terms, held as `sum * 2^exp`: a plain `f64` sum of radii
/// or errors near `f64::MAX` overflows to infinity and its mean with it, so that a finite
/// mean radius was reported as none. While the sum stays below `f64::MAX` the exponent is 0
/// and every addition is the plain one, bit for bit; past it the sum is halved (exact) and
/// later terms are scaled by the same power of two.
///
/// ```
/// use cpnav_conformal::FiniteSum;
/// let mut s = FiniteSum::default();
/// s.add(f64::MAX);
/// s.add(f64::MAX);
/// assert_eq!(s.mean(2), Some(f64::MAX));
/// let mut t = FiniteSum::default();
/// t.add(0.1);
/// t.add(0.2);
/// assert_eq!(t.mean(2), Some((0.1 + 0.2) / 2.0));
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FiniteSum {
    sum: f64,
    exp: i32,
}

impl FiniteSum {
    /// Adds a term; an infinite, NaN or negative one is ignored (callers count those apart).
    pub fn add(&mut self, x: f64) {
        if !(x.is_finite() && x >= 0.0) {
            return;
        }
        let scaled = x * 2f64.powi(-self.exp);
        let next = self.sum + scaled;
        if next.is_finite() {
            self.sum = next;
        } else {
            // both halves are at most f64::MAX / 2: their sum is finite
            self.sum = self.sum * 0.5 + scaled * 0.5;
            self.exp += 1;
        }
    }

    /// The mean of `n` terms, `None` for `n = 0`; at most the largest term, so finite.
    pub fn mean(&self, n: usize) -> Option<f64> {
        (n > 0).then(|| self.sum / n as f64 * 2f64.powi(self.exp))
    }

    /// The sum itself (infinite where it passes `f64::MAX`).
    pub fn value(&self) -> f64 {
        self.sum * 2f64.powi(self.exp)
    }
}

/// Serialised as [`FiniteSum::value`], the number a plain sum field held.
impl serde::Serialize for FiniteSum {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(self.value())
    }
}

#[cfg(test)]
mod tests {
    use super::FiniteSum;

    #[test]
    fn huge_terms_keep_a_finite_mean_and_small_ones_the_plain_sum() {
        let mut s = FiniteSum::default();
        let terms = [1.7e308, 1.5e308, 1.0, 1.7e308];
        for x in terms {
            s.add(x);
        }
        let mean = s.mean(4).unwrap();
        let want = terms.iter().map(|x| x / 4.0).sum::<f64>();
        assert!((mean - want).abs() <= 1e-15 * want, "{mean} {want}");
        let mut plain = FiniteSum::default();
        let mut sum = 0.0;
        for i in 0..1000 {
            let x = (i as f64 * 0.37).sin().abs() * 3.0;
            plain.add(x);
            sum += x;
        }
        assert_eq!(plain.mean(1000), Some(sum / 1000.0));
        assert_eq!(FiniteSum::default().mean(0), None);
        assert_eq!(plain.value(), sum);
        assert_eq!(s.value(), f64::INFINITY);
    }
}
