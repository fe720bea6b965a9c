//! Where the fields and line ends of atom rows are, found 64 bytes at a time.
//!
//! Rows are mostly digits; finding each field's end byte by byte costs a mispredicted loop
//! exit per field. Instead each 64-byte block is classified at once (AVX-512 where the CPU
//! has it, else SSE2 on x86-64, a plain loop elsewhere) into bit masks: separators (space,
//! tab, newline), newlines, and bytes that cannot occur in a row of numbers (anything but
//! digits, `+ - . e E` and separators). The
//! [`Tokens`] iterator then yields, in order, the start of every field and the position of
//! every newline, by bit arithmetic on those masks. The row parser uses it to step over the
//! columns a run does not need without looking at their bytes, and to convert only the
//! others.

/// The masks of one 64-byte block: bit i describes byte i.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Block {
    separator: u64,
    newline: u64,
    stray: u64,
}

/// Field starts and newlines of a text, in order; see the module docs.
#[derive(Debug)]
pub struct Tokens<'a> {
    text: &'a [u8],
    /// Start of the next block to classify.
    next: usize,
    /// Start of the current block.
    base: usize,
    /// Events of the current block not yet yielded, and which of its bytes are newlines.
    events: u64,
    newlines: u64,
    /// Whether the byte before the next block is a separator (the text start counts as one).
    after_separator: bool,
    /// The first stray byte seen so far.
    first_stray: usize,
    /// The block classifier for this CPU.
    classify: fn(&[u8; 64]) -> Block,
}

impl<'a> Tokens<'a> {
    /// Tokens of `text`, from its start.
    pub fn new(text: &'a [u8]) -> Tokens<'a> {
        Tokens {
            text,
            next: 0,
            base: 0,
            events: 0,
            newlines: 0,
            after_separator: true,
            first_stray: usize::MAX,
            classify: classifier(),
        }
    }

    /// Position of the next event: a field's first byte, or a newline (`text[i] == b'\n'`);
    /// `None` at the end of the text.
    #[cfg(test)]
    pub fn next_event(&mut self) -> Option<usize> {
        let bit = self.pop()?;
        Some(self.base + bit.trailing_zeros() as usize)
    }

    /// The bit of the next event in the current block (refilled as needed), taken off the
    /// events; `None` at the end of the text.
    #[inline(always)]
    fn pop(&mut self) -> Option<u64> {
        while self.events == 0 {
            self.advance()?;
        }
        let bit = self.events & self.events.wrapping_neg();
        self.events ^= bit;
        Some(bit)
    }

    /// Position of the next event when it is a field's first byte; `None` when it is a
    /// newline or the text ends.
    #[inline(always)]
    pub fn next_field(&mut self) -> Option<usize> {
        let bit = self.pop()?;
        (bit & self.newlines == 0).then(|| self.base + bit.trailing_zeros() as usize)
    }

    /// Steps over the next `n` fields; `None` when a newline or the end of the text comes
    /// first.
    #[inline(always)]
    pub fn skip_fields(&mut self, n: usize) -> Option<()> {
        for _ in 0..n {
            if self.pop()? & self.newlines != 0 {
                return None;
            }
        }
        Some(())
    }

    /// Position of the next event when it is a newline; `None` when it is a field or the
    /// text ends.
    #[inline(always)]
    pub fn next_newline(&mut self) -> Option<usize> {
        let bit = self.pop()?;
        (bit & self.newlines != 0).then(|| self.base + bit.trailing_zeros() as usize)
    }

    /// The first byte seen that cannot be part of a row of numbers (in the blocks classified
    /// so far: up to 63 bytes past the last event yielded), if any.
    pub fn first_stray(&self) -> Option<usize> {
        (self.first_stray != usize::MAX).then_some(self.first_stray)
    }

    /// Classifies the next block; `None` past the end.
    #[inline(never)]
    fn advance(&mut self) -> Option<()> {
        let start = self.next;
        let rest = self.text.get(start..).filter(|r| !r.is_empty())?;
        let block = match rest.first_chunk::<64>() {
            Some(full) => (self.classify)(full),
            None => {
                let mut padded = [b' '; 64];
                padded[..rest.len()].copy_from_slice(rest);
                (self.classify)(&padded)
            }
        };
        let field_starts = !block.separator & (block.separator << 1 | self.after_separator as u64);
        self.events = field_starts | block.newline;
        self.newlines = block.newline;
        self.after_separator = block.separator >> 63 == 1;
        if block.stray != 0 && self.first_stray == usize::MAX {
            self.first_stray = start + block.stray.trailing_zeros() as usize;
        }
        self.base = start;
        self.next = start + 64;
        Some(())
    }
}

/// The fastest block classifier this CPU runs.
fn classifier() -> fn(&[u8; 64]) -> Block {
    #[cfg(target_arch = "x86_64")]
    {
        if avx512::available() {
            return avx512::classify;
        }
        sse2::classify
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        classify_bytes
    }
}

/// [`classify`] one byte at a time: the reference the SIMD version is tested against.
#[cfg(any(test, not(target_arch = "x86_64")))]
fn classify_bytes(block: &[u8; 64]) -> Block {
    let mut b = Block {
        separator: 0,
        newline: 0,
        stray: 0,
    };
    for (i, &c) in block.iter().enumerate() {
        let newline = c == b'\n';
        let separator = newline || c == b' ' || c == b'\t';
        let numeric = c.is_ascii_digit() || matches!(c, b'+' | b'-' | b'.' | b'e' | b'E');
        b.separator |= u64::from(separator) << i;
        b.newline |= u64::from(newline) << i;
        b.stray |= u64::from(!separator && !numeric) << i;
    }
    b
}

#[cfg(target_arch = "x86_64")]
mod sse2 {
    //! SSE2 is part of every x86-64 CPU, so no feature detection is needed.
    use super::Block;
    use std::arch::x86_64::{
        __m128i, _mm_cmpeq_epi8, _mm_loadu_si128, _mm_min_epu8, _mm_movemask_epi8, _mm_or_si128,
        _mm_set1_epi8, _mm_sub_epi8,
    };

    /// The masks of 64 bytes, 16 at a time.
    pub(super) fn classify(block: &[u8; 64]) -> Block {
        let mut b = Block {
            separator: 0,
            newline: 0,
            stray: 0,
        };
        for (k, chunk) in block.chunks_exact(16).enumerate() {
            let chunk: &[u8; 16] = chunk.try_into().expect("16 bytes");
            let (separator, newline, ok) = classify16(chunk);
            b.separator |= u64::from(separator) << (16 * k);
            b.newline |= u64::from(newline) << (16 * k);
            b.stray |= u64::from(!ok & 0xffff) << (16 * k);
        }
        b
    }

    /// Masks (separator, newline, separator or numeric) of 16 bytes.
    #[inline(always)]
    fn classify16(chunk: &[u8; 16]) -> (u32, u32, u32) {
        // SAFETY: the load reads exactly the 16 bytes of `chunk` (unaligned loads are
        // allowed); the other intrinsics only compute on registers.
        unsafe {
            let x = _mm_loadu_si128(chunk.as_ptr().cast::<__m128i>());
            let eq = |c: u8| _mm_cmpeq_epi8(x, _mm_set1_epi8(c as i8));
            let newline = eq(b'\n');
            let separator = _mm_or_si128(_mm_or_si128(newline, eq(b' ')), eq(b'\t'));
            // c - '0' ≤ 9 as unsigned bytes: min(d, 9) == d.
            let d = _mm_sub_epi8(x, _mm_set1_epi8(b'0' as i8));
            let digit = _mm_cmpeq_epi8(_mm_min_epu8(d, _mm_set1_epi8(9)), d);
            let exponent = _mm_cmpeq_epi8(
                _mm_or_si128(x, _mm_set1_epi8(0x20)),
                _mm_set1_epi8(b'e' as i8),
            );
            let signs = _mm_or_si128(eq(b'+'), eq(b'-'));
            let numeric =
                _mm_or_si128(_mm_or_si128(digit, eq(b'.')), _mm_or_si128(signs, exponent));
            let mask = |v| _mm_movemask_epi8(v) as u32;
            (
                mask(separator),
                mask(newline),
                mask(_mm_or_si128(separator, numeric)),
            )
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    //! The 64 bytes of a block in one register: each test is one compare into a bit mask.
    use super::Block;
    use std::arch::x86_64::{
        _mm512_cmpeq_epi8_mask, _mm512_cmple_epu8_mask, _mm512_loadu_si512, _mm512_or_si512,
        _mm512_set1_epi8, _mm512_sub_epi8,
    };

    /// Whether this CPU has the AVX-512 (F and BW) instructions [`classify`] uses.
    pub(super) fn available() -> bool {
        is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512bw")
    }

    /// The masks of 64 bytes; only handed out by [`super::classifier`] when [`available`].
    pub(super) fn classify(block: &[u8; 64]) -> Block {
        // SAFETY: `classifier` returns this function only when the CPU has AVX-512 F and BW.
        unsafe { masks(block) }
    }

    #[target_feature(enable = "avx512f,avx512bw")]
    fn masks(block: &[u8; 64]) -> Block {
        // SAFETY: the load reads exactly the 64 bytes of `block` (unaligned loads are allowed).
        let x = unsafe { _mm512_loadu_si512(block.as_ptr().cast()) };
        let newline = _mm512_cmpeq_epi8_mask(x, _mm512_set1_epi8(b'\n' as i8));
        let separator = newline
            | _mm512_cmpeq_epi8_mask(x, _mm512_set1_epi8(b' ' as i8))
            | _mm512_cmpeq_epi8_mask(x, _mm512_set1_epi8(b'\t' as i8));
        // c - '0' ≤ 9 as unsigned bytes.
        let d = _mm512_sub_epi8(x, _mm512_set1_epi8(b'0' as i8));
        let digit = _mm512_cmple_epu8_mask(d, _mm512_set1_epi8(9));
        let lower = _mm512_or_si512(x, _mm512_set1_epi8(0x20));
        let numeric = digit
            | _mm512_cmpeq_epi8_mask(lower, _mm512_set1_epi8(b'e' as i8))
            | _mm512_cmpeq_epi8_mask(x, _mm512_set1_epi8(b'.' as i8))
            | _mm512_cmpeq_epi8_mask(x, _mm512_set1_epi8(b'+' as i8))
            | _mm512_cmpeq_epi8_mask(x, _mm512_set1_epi8(b'-' as i8));
        Block {
            separator,
            newline,
            stray: !(separator | numeric),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Events found one byte at a time.
    fn events_by_bytes(text: &[u8]) -> Vec<usize> {
        let sep = |c: u8| matches!(c, b' ' | b'\t' | b'\n');
        (0..text.len())
            .filter(|&i| text[i] == b'\n' || (!sep(text[i]) && (i == 0 || sep(text[i - 1]))))
            .collect()
    }

    fn all_events(text: &[u8]) -> Vec<usize> {
        let mut t = Tokens::new(text);
        std::iter::from_fn(|| t.next_event()).collect()
    }

    #[test]
    fn simd_masks_agree_with_the_byte_loop_on_every_byte_value() {
        let mut s = 0x2545_f491_4f6c_dd1d_u64;
        for round in 0..2000 {
            let mut block = [0u8; 64];
            for (i, b) in block.iter_mut().enumerate() {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                // every byte value, and runs of the characters of rows
                *b = if round < 4 {
                    (64 * round + i) as u8
                } else {
                    let chars = b"0123456789 \n\t+-.eE\rxnE";
                    chars[(s % chars.len() as u64) as usize]
                };
            }
            let expected = classify_bytes(&block);
            assert_eq!(classifier()(&block), expected, "{block:?}");
            #[cfg(target_arch = "x86_64")]
            assert_eq!(sse2::classify(&block), expected, "{block:?}");
        }
    }

    #[test]
    fn yields_field_starts_and_newlines_across_blocks() {
        let row = "12 1 -0.5 3.25e-05\t7  \n";
        let text: String = (0..9).map(|k| format!("{k}{row}")).collect();
        assert_eq!(
            all_events(text.as_bytes()),
            events_by_bytes(text.as_bytes())
        );
        let odd = b" 1  22\n\n333 4444 55555 666666 7777777 88888888 999999999 1111111111 x";
        assert_eq!(all_events(odd), events_by_bytes(odd));
        assert!(all_events(b"").is_empty());
    }

    #[test]
    fn fields_and_newlines_are_told_apart_across_blocks() {
        // Rows of three fields, 25 bytes each: the third row crosses the first block's end.
        let row = "123456789 -0.25 7.5e-05\t\n";
        let mut text = row.repeat(3);
        text.push_str("1 2\n");
        let mut t = Tokens::new(text.as_bytes());
        for r in 0..3 {
            assert_eq!(t.next_field(), Some(25 * r));
            assert_eq!(t.skip_fields(2), Some(()));
            assert_eq!(t.next_newline(), Some(25 * r + 24));
        }
        // A short row: the third field is its newline.
        assert_eq!(t.next_field(), Some(75));
        assert_eq!(t.skip_fields(2), None);
        let mut t = Tokens::new(b"1 2\n3");
        assert_eq!(t.next_newline(), None, "a field is not a newline");
        assert_eq!(t.next_field(), Some(2));
        assert_eq!(t.next_field(), None, "a newline is not a field");
        assert_eq!(t.next_field(), Some(4));
        assert_eq!(t.next_field(), None, "the end of the text");
    }

    #[test]
    fn reports_the_first_stray_byte() {
        let mut text = vec![b'1'; 200];
        text[150] = b'n';
        text[170] = 0;
        let mut t = Tokens::new(&text);
        while t.next_event().is_some() {}
        assert_eq!(t.first_stray(), Some(150));
        let mut t = Tokens::new(b"1 2\r\n");
        while t.next_event().is_some() {}
        assert_eq!(t.first_stray(), Some(3));
        let mut t = Tokens::new(b"1 -2.5E+3\n");
        while t.next_event().is_some() {}
        assert_eq!(t.first_stray(), None);
    }
}
