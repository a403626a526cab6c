//! The miscoverage rate as an exact rational number.
//!
//! The split-conformal rank is `r = ceil((n + 1)(1 - a))`. Computing it in floating point is
//! wrong for many pairs: `(999 + 1) * (1 - 0.059)` is `941.0000000000001` in f64, whose ceiling
//! is 942, not the exact 941 (2388 such pairs with three-decimal `a` and `n < 2000`). This module
//! stores `a = num / den` exactly (from its decimal text, `0.3` is `3/10`) and computes the rank
//! in integer arithmetic.

use crate::error::{ConformalError, Result};
use std::fmt;
use std::str::FromStr;

/// A miscoverage rate `a` in the open interval (0, 1), stored exactly as `num / den`.
///
/// # Example
/// ```
/// use cpnav_conformal::Miscoverage;
/// let a: Miscoverage = "0.05".parse()?;
/// assert_eq!(a.ratio(), (1, 20));
/// assert_eq!(a.rank(19), 19);        // ceil(20 * 0.95) = 19 exactly
/// assert_eq!(a.rank(100), 96);       // ceil(101 * 0.95) = ceil(95.95) = 96
/// assert!((a.confidence() - 0.95).abs() < 1e-15);
/// # Ok::<(), cpnav_conformal::ConformalError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Miscoverage {
    num: u64,
    den: u64,
}

fn gcd(mut a: u64, mut b: u64) -> u64 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

impl Miscoverage {
    /// The largest number of decimal places accepted (so that `den` fits a `u64`).
    pub const MAX_DECIMALS: u32 = 18;

    /// Builds `num / den`, reduced.
    ///
    /// # Errors
    /// [`ConformalError::MiscoverageOutOfRange`] unless `0 < num < den`.
    pub fn from_ratio(num: u64, den: u64) -> Result<Self> {
        if num == 0 || den == 0 || num >= den {
            return Err(ConformalError::MiscoverageOutOfRange {
                value: format!("{num}/{den}"),
            });
        }
        let g = gcd(num, den);
        Ok(Self {
            num: num / g,
            den: den / g,
        })
    }

    /// Builds a miscoverage from an `f64` through its shortest round-trip decimal text
    /// (`0.1_f64` becomes exactly `1/10`, the number the user wrote).
    ///
    /// # Errors
    /// Out of range, NaN, or more than [`Self::MAX_DECIMALS`] decimal places.
    pub fn new(value: f64) -> Result<Self> {
        if !value.is_finite() {
            return Err(ConformalError::MiscoverageOutOfRange {
                value: value.to_string(),
            });
        }
        format!("{value}").parse()
    }

    /// `(num, den)` in lowest terms.
    pub fn ratio(self) -> (u64, u64) {
        (self.num, self.den)
    }

    /// The miscoverage as the nearest `f64`.
    pub fn value(self) -> f64 {
        self.num as f64 / self.den as f64
    }

    /// The confidence `1 - a` as the nearest `f64`.
    pub fn confidence(self) -> f64 {
        (self.den - self.num) as f64 / self.den as f64
    }

    /// The split-conformal rank `ceil((n + 1)(1 - a))`, in exact integer arithmetic.
    ///
    /// A rank larger than `n` means the conformal quantile is infinite.
    pub fn rank(self, n: usize) -> usize {
        let n1 = n as u128 + 1;
        let keep = (self.den - self.num) as u128;
        let den = self.den as u128;
        (n1 * keep).div_ceil(den) as usize
    }

    /// The rank `ceil(m (1 - a))` of the empirical `1 - a` quantile of `m` values (no `+ 1`:
    /// the best constant radius in hindsight), in exact integer arithmetic; at most `m`.
    ///
    /// ```
    /// use cpnav_conformal::Miscoverage;
    /// // 10 (1 - 0.7) = 3 exactly, where the float product is 3.0000000000000004
    /// assert_eq!(Miscoverage::new(0.7)?.empirical_rank(10), 3);
    /// assert_eq!(Miscoverage::new(0.1)?.empirical_rank(127), 115);
    /// # Ok::<(), cpnav_conformal::ConformalError>(())
    /// ```
    pub fn empirical_rank(self, m: usize) -> usize {
        let keep = (self.den - self.num) as u128;
        ((m as u128 * keep).div_ceil(self.den as u128)) as usize
    }

    /// The smallest calibration size `n` for which the quantile is finite (`rank(n) <= n`).
    pub fn min_samples(self) -> usize {
        // rank(n) <= n  <=>  (n+1)(den-num) <= n den  <=>  n >= (den-num)/num
        ((self.den - self.num) as u128).div_ceil(self.num as u128) as usize
    }
}

impl FromStr for Miscoverage {
    type Err = ConformalError;

    /// Parses a decimal number such as `0.05`, `.1`, `5e-2` or `1/20` exactly.
    fn from_str(text: &str) -> Result<Self> {
        let s = text.trim();
        let syntax = || ConformalError::MiscoverageSyntax {
            value: text.to_string(),
        };
        let range = || ConformalError::MiscoverageOutOfRange {
            value: text.to_string(),
        };
        if let Some((a, b)) = s.split_once('/') {
            let num: u64 = a.trim().parse().map_err(|_| syntax())?;
            let den: u64 = b.trim().parse().map_err(|_| syntax())?;
            return Self::from_ratio(num, den).map_err(|_| range());
        }
        let (mantissa, exponent) = match s.find(['e', 'E']) {
            Some(i) => {
                let e: i32 = s[i + 1..].parse().map_err(|_| syntax())?;
                (&s[..i], e)
            }
            None => (s, 0),
        };
        let mantissa = mantissa.strip_prefix('+').unwrap_or(mantissa);
        if mantissa.starts_with('-') {
            return Err(range());
        }
        let (int_part, frac_part) = mantissa.split_once('.').unwrap_or((mantissa, ""));
        if int_part.is_empty() && frac_part.is_empty()
            || !int_part.bytes().all(|b| b.is_ascii_digit())
            || !frac_part.bytes().all(|b| b.is_ascii_digit())
        {
            return Err(syntax());
        }
        // value = int_part.frac_part * 10^exponent = D / 10^(len(frac) - exponent)
        let all: String = format!("{int_part}{frac_part}");
        let trimmed = all.trim_start_matches('0');
        if trimmed.is_empty() {
            return Err(range());
        }
        let mut scale = frac_part.len() as i64 - exponent as i64;
        // strip trailing zeros of the digit string into the scale
        let mut digit_str = trimmed.to_string();
        while scale > 0 && digit_str.ends_with('0') {
            digit_str.pop();
            scale -= 1;
        }
        if scale <= 0 {
            // an integer >= 1: out of range
            return Err(range());
        }
        if scale > Self::MAX_DECIMALS as i64 || digit_str.len() > 19 {
            if digit_str.len() as i64 > scale {
                // at least 1: out of range, however many digits it has
                return Err(range());
            }
            return Err(ConformalError::MiscoverageTooPrecise {
                value: s.to_string(),
                max_decimals: Self::MAX_DECIMALS,
            });
        }
        let num: u64 = digit_str.parse().map_err(|_| syntax())?;
        let den = 10u64.pow(scale as u32);
        Self::from_ratio(num, den).map_err(|_| range())
    }
}

impl fmt::Display for Miscoverage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.value())
    }
}

impl serde::Serialize for Miscoverage {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_f64(self.value())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_decimals_exactly() {
        let cases = [
            ("0.3", (3, 10)),
            (".1", (1, 10)),
            ("0.05", (1, 20)),
            ("5e-2", (1, 20)),
            ("0.500", (1, 2)),
            ("1/3", (1, 3)),
            ("0.000001", (1, 1_000_000)),
            ("2.5e-1", (1, 4)),
        ];
        for (text, ratio) in cases {
            assert_eq!(
                text.parse::<Miscoverage>().unwrap().ratio(),
                ratio,
                "{text}"
            );
        }
    }

    #[test]
    fn rejects_out_of_range_and_garbage() {
        for text in [
            "0", "1", "1.0", "-0.1", "2", "abc", "", ".", "0.1.2", "nan", "1e400",
        ] {
            assert!(text.parse::<Miscoverage>().is_err(), "{text}");
        }
        assert!(Miscoverage::new(f64::NAN).is_err());
        assert!(matches!(
            "12345678901234567890.5".parse::<Miscoverage>(),
            Err(ConformalError::MiscoverageOutOfRange { .. })
        ));
        assert!(Miscoverage::new(0.0).is_err());
        assert!(Miscoverage::new(1.0).is_err());
    }

    #[test]
    fn miscoverage_1e_300_is_too_precise_not_a_syntax_error() {
        let e = "1e-300".parse::<Miscoverage>().unwrap_err();
        assert!(
            matches!(e, ConformalError::MiscoverageTooPrecise { .. }),
            "{e:?}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains("1e-300")
                && msg.contains("18 decimal places")
                && !msg.contains("not a decimal"),
            "{msg}"
        );
        assert!("1e-18".parse::<Miscoverage>().is_ok());
        assert!(matches!(
            "0.1234567890123456789".parse::<Miscoverage>(),
            Err(ConformalError::MiscoverageTooPrecise { .. })
        ));
    }

    #[test]
    fn float_input_uses_the_written_decimal() {
        assert_eq!(Miscoverage::new(0.1).unwrap().ratio(), (1, 10));
        assert_eq!(Miscoverage::new(0.3).unwrap().ratio(), (3, 10));
    }

    #[test]
    fn rank_where_the_float_formula_is_off_by_one() {
        // float: (999+1)*(1-0.059) = 941.0000000000001 -> 942; exact: 941
        assert_eq!(((999.0 + 1.0) * (1.0_f64 - 0.059)).ceil() as usize, 942);
        assert_eq!(Miscoverage::new(0.059).unwrap().rank(999), 941);
        assert_eq!(Miscoverage::new(0.172).unwrap().rank(249), 207);
        let a = Miscoverage::new(0.05).unwrap();
        assert_eq!(a.rank(19), 19);
        assert_eq!(a.min_samples(), 19);
        assert_eq!(a.rank(18), 19);
    }
}
