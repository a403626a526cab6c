//! Numbers in CSV fields, read exactly as `str::parse::<f64>` reads them, but faster for the
//! plain decimals that data files are made of (the scores and obstacle files of cpnav hold
//! hundreds of thousands of them, and `from_str` was a large part of reading one).
//!
//! ```text
//! [+-]digits[.digits]  with at most 2^53 as the digits (read as one integer m)
//!                      and k <= 22 digits after the point:   x = m / 10^k
//! ```
//! Both `m` and `10^k` are exact doubles then, so `m / 10^k` is one IEEE division: the correctly
//! rounded value of the decimal, which is what `from_str` (correctly rounded) returns, bit for
//! bit (Clinger's fast path). Every other text (exponents, long mantissas, `inf`, `NaN`, words)
//! goes to `from_str`.

/// `10^k` for `k <= 22`, each an exact double.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parses a CSV field as `f64`, giving exactly what `str::parse::<f64>` gives (`None` where it
/// fails, NaN and infinities included: callers reject those themselves); the field is not
/// trimmed.
///
/// # Example
/// ```
/// use cpnav_conformal::parse_csv_number;
/// assert_eq!(parse_csv_number(b"40.24"), Some(40.24));
/// assert_eq!(parse_csv_number(b"-1e3"), Some(-1000.0));
/// assert!(parse_csv_number(b"inf").is_some_and(f64::is_infinite));
/// assert_eq!(parse_csv_number(b"4,5"), None);
/// ```
#[inline]
pub fn parse_csv_number(field: &[u8]) -> Option<f64> {
    fast_decimal(field).or_else(|| std::str::from_utf8(field).ok()?.parse().ok())
}

/// An integer CSV field, exactly as `str::parse::<i64>` reads it: an optional sign and decimal
/// digits.
///
/// # Example
/// ```
/// use cpnav_conformal::parse_csv_integer;
/// assert_eq!(parse_csv_integer(b"-12"), Some(-12));
/// assert_eq!(parse_csv_integer(b"1.0"), None);
/// ```
#[inline]
pub fn parse_csv_integer(field: &[u8]) -> Option<i64> {
    let (negative, digits) = match field {
        [b'-', rest @ ..] => (true, rest),
        [b'+', rest @ ..] => (false, rest),
        _ => (false, field),
    };
    if digits.is_empty() {
        return None;
    }
    if digits.len() <= 18 {
        // below 10^18 < 2^63: no overflow to check
        let mut v: i64 = 0;
        for &b in digits {
            let d = b.wrapping_sub(b'0');
            if d >= 10 {
                return None;
            }
            v = v * 10 + i64::from(d);
        }
        return Some(if negative { -v } else { v });
    }
    // accumulate negatively so that i64::MIN parses too
    let mut v: i64 = 0;
    for &b in digits {
        let d = b.wrapping_sub(b'0');
        if d >= 10 {
            return None;
        }
        v = v.checked_mul(10)?.checked_sub(i64::from(d))?;
    }
    if negative { Some(v) } else { v.checked_neg() }
}

/// The fast path of [`parse_csv_number`], `None` where it does not apply.
#[inline]
fn fast_decimal(field: &[u8]) -> Option<f64> {
    let (negative, body) = match field {
        [b'-', rest @ ..] => (true, rest),
        [b'+', rest @ ..] => (false, rest),
        _ => (false, field),
    };
    // at most 19 digits: `m` cannot overflow
    if body.is_empty() || body.len() > 19 {
        return None;
    }
    let mut m = 0u64;
    let mut i = 0;
    while let Some(d) = body
        .get(i)
        .map(|b| b.wrapping_sub(b'0'))
        .filter(|&d| d < 10)
    {
        m = m * 10 + u64::from(d);
        i += 1;
    }
    let integer_digits = i;
    let mut fraction = 0;
    if i < body.len() {
        if body[i] != b'.' {
            return None;
        }
        i += 1;
        let start = i;
        while let Some(&b) = body.get(i) {
            let d = b.wrapping_sub(b'0');
            if d >= 10 {
                return None;
            }
            m = m * 10 + u64::from(d);
            i += 1;
        }
        fraction = i - start;
    }
    if integer_digits + fraction == 0 || m > 1 << 53 || fraction >= POW10.len() {
        return None;
    }
    let x = m as f64 / POW10[fraction];
    Some(if negative { -x } else { x })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::ChaCha8Rng;
    use rand::{RngExt, SeedableRng};

    fn same(text: &str) {
        let want = text.parse::<f64>().ok().map(f64::to_bits);
        let got = parse_csv_number(text.as_bytes()).map(f64::to_bits);
        assert_eq!(got, want, "{text:?}");
    }

    #[test]
    fn integers_parse_exactly_as_from_str() {
        for text in [
            "0",
            "-0",
            "+7",
            "007",
            "-12",
            "999999999999999999",
            "-999999999999999999",
            "1000000000000000000",
            "000000000000000000000000001",
            "9223372036854775807",
            "-9223372036854775808",
            "9223372036854775808",
            "-9223372036854775809",
            "",
            "+",
            "-",
            "+-1",
            "1a",
            "1.0",
            "1e3",
            " 1",
            "\u{0660}",
        ] {
            let got = parse_csv_integer(text.as_bytes());
            assert_eq!(got, text.parse::<i64>().ok(), "{text:?}");
        }
    }

    #[test]
    fn numbers_parse_exactly_as_from_str() {
        for text in [
            "0",
            "-0",
            "+1",
            "1.",
            ".5",
            "-.5",
            ".",
            "",
            "-",
            "+",
            "1.2.3",
            "1e3",
            "1E-3",
            "2.5e+2",
            "inf",
            "-infinity",
            "NaN",
            "nan",
            "9007199254740992",
            "9007199254740993",
            "9007199254740993.0",
            "0.1",
            "0.30000000000000004",
            "123456789012345678901234567890",
            "1.7976931348623157e308",
            "1e999",
            "4.9e-324",
            "0.0000000000000000000001",
            "0.00000000000000000000001",
            "0x10",
            "1_000",
            "1,2",
            "9999999999999999",
            "999999999999999.9",
            ".999999999999999",
            "0000000000000000",
            "9007199254740993",
            "900719925474099.3",
            "1234567890123456",
            "123456789012345.6",
            ".",
            "..",
            "5.",
            "-5.",
            "0.5",
            "40.24",
            "--1",
            "1-",
            " 1",
            "1 ",
        ] {
            same(text);
        }
    }

    #[test]
    fn random_short_texts_parse_exactly_as_from_str() {
        let alphabet = b"0123456789012345678901234567890123456789....+-eE x/:";
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..300_000 {
            let len = rng.random_range(0..=20usize);
            let text: String = (0..len)
                .map(|_| char::from(alphabet[rng.random_range(0..alphabet.len())]))
                .collect();
            same(&text);
            assert_eq!(
                parse_csv_integer(text.as_bytes()),
                text.parse::<i64>().ok(),
                "{text:?}"
            );
        }
    }

    #[test]
    fn random_decimals_parse_exactly_as_from_str() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..100_000 {
            let digits = rng.random_range(1..=24usize);
            let mut text: String = match rng.random_range(0..4) {
                0 => "-".into(),
                1 => "+".into(),
                _ => String::new(),
            };
            let point = rng.random_range(0..=digits + 2);
            for i in 0..digits {
                if i == point {
                    text.push('.');
                }
                text.push(char::from(b'0' + rng.random_range(0..10u8)));
            }
            same(&text);
        }
    }
}
