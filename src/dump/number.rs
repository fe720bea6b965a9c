//! Reading a real number at the start of a byte slice, fast for what dumps hold.
//!
//! Dump values are short decimals (`%g`: 6 significant digits; `%.12g`; `%e`). For those the
//! significand m (≤ 19 digits) and the decimal exponent e are read in one loop, and when
//! m ≤ 2⁵³ and |e| ≤ 22 both m and 10^|e| are exact doubles, so one IEEE multiplication or
//! division gives the correctly rounded value (Clinger's fast path). Everything else (17-digit
//! round-trip values, huge exponents, `inf`, `nan`) goes to fast-float2, which is also
//! correctly rounded: the result never depends on the path taken.

/// Exact powers of ten as doubles.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The finite number at the start of `b` and the bytes it takes, or `None` when no number
/// is there or it is not finite (`inf`, `nan`, overflow). The fast path yields only finite
/// values.
#[inline(always)]
pub fn parse_f64(b: &[u8]) -> Option<(f64, usize)> {
    fast_path(b).or_else(|| slow_path(b))
}

#[cold]
#[inline(never)]
fn slow_path(b: &[u8]) -> Option<(f64, usize)> {
    fast_float2::parse_partial::<f64, _>(b)
        .ok()
        .filter(|(v, _)| v.is_finite())
}

#[inline(always)]
fn digit(b: &[u8], i: usize) -> Option<u64> {
    let d = b.get(i)?.wrapping_sub(b'0');
    (d <= 9).then_some(d as u64)
}

/// Clinger's fast path, or `None` to fall back.
#[inline(always)]
fn fast_path(b: &[u8]) -> Option<(f64, usize)> {
    // The sign without a branch: signs of velocities and forces are random, a branch on
    // them would be mispredicted half the time.
    let first = b.first().copied().unwrap_or(0);
    let neg = first == b'-';
    let mut i = usize::from(neg | (first == b'+'));
    let start = i;
    let mut m: u64 = 0;
    while let Some(d) = digit(b, i) {
        m = m.wrapping_mul(10).wrapping_add(d);
        i += 1;
    }
    let int_digits = i - start;
    let mut frac = 0;
    if b.get(i) == Some(&b'.') {
        i += 1;
        let f0 = i;
        while let Some(d) = digit(b, i) {
            m = m.wrapping_mul(10).wrapping_add(d);
            i += 1;
        }
        frac = i - f0;
    }
    let digits = int_digits + frac;
    if digits == 0 || digits > 19 {
        return None;
    }
    let mut e = -(frac as i64);
    if let Some(b'e' | b'E') = b.get(i) {
        i += 1;
        let eneg = b.get(i) == Some(&b'-');
        i += usize::from(eneg || b.get(i) == Some(&b'+'));
        let e0 = i;
        let mut x: i64 = 0;
        while let Some(d) = digit(b, i) {
            x = x * 10 + d as i64;
            i += 1;
            if i - e0 > 4 {
                return None;
            }
        }
        if i == e0 {
            return None;
        }
        e += if eneg { -x } else { x };
    }
    if m > 1 << 53 || !(-22..=22).contains(&e) {
        return None;
    }
    let v = if e < 0 {
        m as f64 / POW10[(-e) as usize]
    } else {
        m as f64 * POW10[e as usize]
    };
    Some((f64::from_bits(v.to_bits() | u64::from(neg) << 63), i))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(s: &str) {
        let expected: f64 = s.parse().unwrap();
        let (v, used) = parse_f64(s.as_bytes()).unwrap();
        assert_eq!(used, s.len(), "{s}");
        assert_eq!(v.to_bits(), expected.to_bits(), "{s}: {v} vs {expected}");
        for tail in [" 7", " 1 2 3 4 5 6 7 8 9 10 11 12\n", "\n"] {
            let (v, used) = parse_f64(format!("{s}{tail}").as_bytes()).unwrap();
            assert_eq!((v.to_bits(), used), (expected.to_bits(), s.len()), "{s}");
        }
    }

    #[test]
    fn agrees_with_std_bit_for_bit() {
        for s in [
            "0",
            "-0",
            "1",
            "+1",
            "1.",
            ".5",
            "-.5",
            "0.1",
            "23.4567",
            "-0.123456",
            "1.23457e-05",
            "6.02214e+23",
            "1e22",
            "1e23",
            "9007199254740993",
            "9007199254740992.0",
            "0.30000000000000004",
            "1.7976931348623157e308",
            "4.9e-324",
            "1e-400",
            "123456789012345678901",
            "1E5",
            "2.5e0",
            "-4.0500000000000000e+01",
            "0.0000000000000000e+00",
            "1e-22",
            "1e-23",
        ] {
            check(s);
        }
        let mut s = 0x1234_5678_u64;
        for _ in 0..20_000 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let v = f64::from_bits(s >> 2) * if s & 1 == 0 { 1.0 } else { -1.0 };
            if v.is_finite() {
                check(&format!("{v:e}"));
                check(&format!("{v}"));
                check(&format!("{:.6e}", v));
                check(&format!("{:.5}", (s % 100_000) as f64 * 1.37));
            }
        }
    }

    #[test]
    fn printf_forms_and_edges() {
        let mut s = 0x9e37_79b9_u64;
        for _ in 0..20_000 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let mag = 10f64.powi((s >> 40) as i32 % 40 - 20);
            let v = (s >> 11) as f64 / (1u64 << 53) as f64 * mag;
            let v = if s & 1 == 0 { v } else { -v };
            for digits in [6, 12, 17] {
                check(&crate::dump::write::c_general(v, digits));
            }
            check(&crate::dump::write::c_exp(v, 16));
        }
        for t in [
            "-0.0218306",
            "-0.000302523",
            "-2.54757e-13",
            "-1.37981e-22",
            "-0",
            "-123456789.123456789",
            "-1234567890123456789",
            "-12345678901234567890",
            "-0.30000000000000004",
            "-1.5e-0005",
            "+2.5",
        ] {
            check(t);
        }
        let (v, used) = parse_f64(b"-1.5e+02   \n").unwrap();
        assert_eq!((v, used), (-150.0, 8));
        let (v, used) = parse_f64(b"-0 \t").unwrap();
        assert!(v == 0.0 && v.is_sign_negative() && used == 2);
        for s in ["-nan", "+inf", "-1e400"] {
            assert!(parse_f64(s.as_bytes()).is_none(), "{s}");
        }
    }

    #[test]
    fn rejects_what_is_not_a_number() {
        for s in ["", "-", ".", "e5", "x1", "+e"] {
            assert!(parse_f64(s.as_bytes()).is_none(), "{s}");
        }
        assert_eq!(parse_f64(b"1e").map(|p| p.1), Some(1));
        for s in ["nan", "-inf", "inf", "1e309", "-2e400"] {
            assert!(parse_f64(s.as_bytes()).is_none(), "{s}");
        }
    }
}
