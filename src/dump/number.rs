//! Reading a real number at the start of a byte slice, fast for what dumps hold.
//!
//! Dump values are short decimals (`%g`: 6 significant digits; `%.12g`; `%e`). For those the
//! significand m (≤ 19 digits) and the decimal exponent e are read in one loop, and when
//! m ≤ 2⁵³ and |e| ≤ 22 both m and 10^|e| are exact doubles, so one IEEE multiplication or
//! division gives the correctly rounded value (Clinger's fast path). Everything else (17-digit
//! round-trip values, huge exponents, `inf`, `nan`) goes to fast-float2, which is also
//! correctly rounded: the result never depends on the path taken.
//!
//! The fast row reader reads whole fields through `Numbers`: byte by byte, or, on x86-64
//! with SSSE3, a field of up to 15 digits and a dot from 16 bytes at once (`Wide`), to the
//! same values bit for bit.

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
    let (neg, mut i) = sign(b);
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

/// How the fast row reader reads a field: the number at the start of `b`, which must be
/// followed by a separator (space, tab or newline); one byte at a time, or 16 bytes at once
/// where the CPU can.
pub(super) trait Numbers {
    /// A real, as [`parse_f64`] reads it.
    fn real(b: &[u8]) -> Option<f64>;
    /// An unsigned integer, as [`parse_uint`] reads it.
    fn uint(b: &[u8]) -> Option<u64>;
    /// A signed integer, as [`parse_int`] reads it.
    fn int(b: &[u8]) -> Option<i64>;
}

/// Numbers read one byte at a time: [`parse_f64`], [`parse_uint`] and [`parse_int`].
pub(super) struct Bytewise;

impl Numbers for Bytewise {
    #[inline(always)]
    fn real(b: &[u8]) -> Option<f64> {
        field(b, parse_f64(b)?)
    }
    #[inline(always)]
    fn uint(b: &[u8]) -> Option<u64> {
        field(b, parse_uint(b)?)
    }
    #[inline(always)]
    fn int(b: &[u8]) -> Option<i64> {
        field(b, parse_int(b)?)
    }
}

/// The value read from the start of `b`, when a separator follows it.
#[inline(always)]
fn field<T>(b: &[u8], (v, used): (T, usize)) -> Option<T> {
    matches!(b.get(used), Some(b' ' | b'\t' | b'\n')).then_some(v)
}

/// An unsigned decimal integer at the start of `b`: (value, digits used).
#[inline]
pub fn parse_uint(b: &[u8]) -> Option<(u64, usize)> {
    let mut v: u64 = 0;
    let mut i = 0;
    while let Some(&c) = b.get(i) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        v = v.checked_mul(10)?.checked_add(d as u64)?;
        i += 1;
    }
    (i > 0).then_some((v, i))
}

/// A signed decimal integer at the start of `b`.
#[inline]
pub fn parse_int(b: &[u8]) -> Option<(i64, usize)> {
    let (neg, skip) = sign(b);
    let (v, used) = parse_uint(&b[skip..])?;
    let v = i64::try_from(v).ok()?;
    Some((if neg { -v } else { v }, used + skip))
}

/// Whether `b` starts with a minus, and the length of its sign (0 or 1), without a branch:
/// signs of velocities and forces are random, a branch on them would be mispredicted half
/// the time.
#[inline(always)]
fn sign(b: &[u8]) -> (bool, usize) {
    let first = b.first().copied().unwrap_or(0);
    let neg = first == b'-';
    (neg, usize::from(neg | (first == b'+')))
}

#[cfg(target_arch = "x86_64")]
pub(super) use wide::Wide;

#[cfg(target_arch = "x86_64")]
mod wide {
    //! Numbers of up to 15 digits read from 16 bytes at once with SSSE3: the digits are
    //! found by compares, the dot is squeezed out and the digits right-aligned by two byte
    //! shuffles, and three multiply-adds sum them. No branch depends on the digits, so the
    //! varying lengths of the fields cost no mispredicted loop exits. Anything else (an
    //! exponent, a longer field, fewer than 17 bytes left) goes to the byte-wise reader.
    use super::{Bytewise, Numbers, POW10, sign};
    use std::arch::x86_64::{
        __m128i, _mm_cmpeq_epi8, _mm_cvtsi128_si64, _mm_loadu_si128, _mm_madd_epi16,
        _mm_maddubs_epi16, _mm_min_epu8, _mm_movemask_epi8, _mm_packs_epi32, _mm_set1_epi8,
        _mm_set1_epi16, _mm_set1_epi32, _mm_shuffle_epi8, _mm_sub_epi8,
    };

    /// Numbers read 16 bytes at once; only for a CPU with SSSE3 (see [`Wide::available`]).
    pub(in crate::dump) struct Wide;

    impl Wide {
        /// Whether this CPU has SSSE3, and POPCNT and BMI1 for the row reader that uses
        /// `Wide` (every x86-64 CPU since 2013 has them).
        pub(in crate::dump) fn available() -> bool {
            is_x86_feature_detected!("ssse3")
                && is_x86_feature_detected!("popcnt")
                && is_x86_feature_detected!("bmi1")
        }
    }

    impl Numbers for Wide {
        #[inline(always)]
        fn real(b: &[u8]) -> Option<f64> {
            // SAFETY: `Wide` is used only where `available` (see its docs).
            match unsafe { real(b) } {
                Some(v) => Some(v),
                None => bytewise_real(b),
            }
        }
        #[inline(always)]
        fn uint(b: &[u8]) -> Option<u64> {
            // SAFETY: as above.
            match unsafe { digits(b, 0, false) } {
                Some((m, _)) => Some(m),
                None => bytewise_uint(b),
            }
        }
        #[inline(always)]
        fn int(b: &[u8]) -> Option<i64> {
            let (neg, skip) = sign(b);
            // SAFETY: as above.
            match unsafe { digits(b, skip, false) } {
                Some((m, _)) => Some(if neg { -(m as i64) } else { m as i64 }),
                None => bytewise_int(b),
            }
        }
    }

    /// The byte-wise readers, out of line: taken only for fields that are not plain.
    #[inline(never)]
    fn bytewise_real(b: &[u8]) -> Option<f64> {
        Bytewise::real(b)
    }

    #[inline(never)]
    fn bytewise_uint(b: &[u8]) -> Option<u64> {
        Bytewise::uint(b)
    }

    #[inline(never)]
    fn bytewise_int(b: &[u8]) -> Option<i64> {
        Bytewise::int(b)
    }

    /// Row `k` squeezes out a dot at byte k: byte j of the result is byte j, or j + 1 from
    /// the dot on.
    static SQUEEZE: [[u8; 16]; 16] = {
        let mut t = [[0; 16]; 16];
        let mut k = 0;
        while k < 16 {
            let mut j = 0;
            while j < 16 {
                t[k][j] = if j < k { j as u8 } else { (j + 1) as u8 };
                j += 1;
            }
            k += 1;
        }
        t
    };

    /// The 16 bytes from `n` right-align the first n bytes (zeros before them).
    static ALIGN: [u8; 32] = {
        let mut t = [0x80; 32];
        let mut j = 0;
        while j < 16 {
            t[16 + j] = j as u8;
            j += 1;
        }
        t
    };

    /// The digits and dot at `b[skip..]`, read from 16 bytes: (significand, digits after
    /// the dot), or `None` when the field is not plain (no digit, two dots, 16 or more
    /// bytes, not followed by a separator: an exponent, say) or `b` is too short.
    #[target_feature(enable = "ssse3")]
    #[inline]
    fn digits(b: &[u8], skip: usize, dot_allowed: bool) -> Option<(u64, usize)> {
        let bytes = b.get(skip..skip + 16)?;
        // SAFETY: the load reads the 16 bytes of `bytes`; the table loads read rows of
        // SQUEEZE (index < 16) and 16 bytes of ALIGN from n ≤ 15; the rest are register
        // operations on a CPU with SSSE3 (this function's target feature).
        unsafe {
            let x = _mm_loadu_si128(bytes.as_ptr().cast::<__m128i>());
            let d = _mm_sub_epi8(x, _mm_set1_epi8(b'0' as i8));
            let digit = _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_min_epu8(d, _mm_set1_epi8(9)), d));
            let dot = _mm_movemask_epi8(_mm_cmpeq_epi8(x, _mm_set1_epi8(b'.' as i8)));
            let dot = if dot_allowed { dot as u32 } else { 0 };
            let len = (!(digit as u32 | dot) | 1 << 16).trailing_zeros() as usize;
            let dots = dot & ((1 << len) - 1);
            let n = len - usize::from(dots != 0);
            if len == 16 || n == 0 || dots & dots.wrapping_sub(1) != 0 {
                return None;
            }
            if !matches!(bytes[len], b' ' | b'\t' | b'\n') {
                return None;
            }
            let at = if dots == 0 {
                len
            } else {
                dots.trailing_zeros() as usize
            };
            let squeezed = _mm_shuffle_epi8(d, _mm_loadu_si128(SQUEEZE[at].as_ptr().cast()));
            let aligned = _mm_shuffle_epi8(squeezed, _mm_loadu_si128(ALIGN.as_ptr().add(n).cast()));
            // Pairs, then fours, then eights of digits: the last holds two 8-digit halves.
            let pairs = _mm_maddubs_epi16(aligned, _mm_set1_epi16(0x010a));
            let fours = _mm_madd_epi16(pairs, _mm_set1_epi32(0x0001_0064));
            let fours = _mm_packs_epi32(fours, fours);
            let eights = _mm_madd_epi16(fours, _mm_set1_epi32(0x0001_2710));
            let halves = _mm_cvtsi128_si64(eights) as u64;
            let m = (halves & 0xffff_ffff) * 100_000_000 + (halves >> 32);
            Some((m, len - at - usize::from(dots != 0)))
        }
    }

    /// [`parse_f64`] for a plain field (see [`digits`]).
    #[target_feature(enable = "ssse3")]
    #[inline]
    fn real(b: &[u8]) -> Option<f64> {
        let (neg, skip) = sign(b);
        let (m, frac) = digits(b, skip, true)?;
        // m < 10^15 < 2^53 and 10^frac (frac < 16) are exact: one division rounds correctly.
        let v = m as f64 / POW10[frac];
        Some(f64::from_bits(v.to_bits() | u64::from(neg) << 63))
    }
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

    /// The wide reader against the byte-wise one, on fields followed by enough bytes for a
    /// 16-byte load and on fields at the end of the text.
    #[cfg(target_arch = "x86_64")]
    fn same_by_both_readers(field: &[u8]) {
        if !Wide::available() {
            return;
        }
        let bits = |r: Option<f64>| r.map(f64::to_bits);
        let mut text = field.to_vec();
        for tail in [&b""[..], b" 1.5 -2 3e4 5 6 7 8 9 10\n"] {
            text.truncate(field.len());
            text.extend_from_slice(tail);
            let shown = String::from_utf8_lossy(&text).into_owned();
            assert_eq!(
                bits(Wide::real(&text)),
                bits(Bytewise::real(&text)),
                "{shown:?}"
            );
            assert_eq!(Wide::uint(&text), Bytewise::uint(&text), "{shown:?}");
            assert_eq!(Wide::int(&text), Bytewise::int(&text), "{shown:?}");
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_wide_reader_agrees_with_the_bytewise_one() {
        for s in [
            "0",
            "-0",
            "+7",
            "1.",
            ".5",
            "-.5",
            ".",
            "-",
            "+",
            "",
            "1..2",
            "1.2.3",
            "12345",
            "0.00535691",
            "-0.0238301",
            "123456789012345",
            "1234567890123456",
            "12345678901234.5",
            "1234567890123.45",
            "999999999999999",
            "1e5",
            "1.5E-3",
            "-6.2e-06",
            "1e",
            "x",
            "-x",
            "+-1",
            "--1",
            "0.335\n",
            "7\t",
            "1\r\n",
            "18446744073709551615",
            "18446744073709551616",
            "9223372036854775808",
            "-9223372036854775808",
        ] {
            same_by_both_readers(s.as_bytes());
        }
        let chars = b"0123456789012345678901234567890123456789.-+eE \n\tx";
        let mut s = 0x853c_49e6_748f_ea9b_u64;
        for _ in 0..200_000 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let len = (s >> 59) as usize % 20;
            let field: Vec<u8> = (0..len)
                .map(|i| chars[((s >> (3 * i % 48)) as usize ^ i) % chars.len()])
                .collect();
            same_by_both_readers(&field);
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
