//! Where the fields and line ends of atom rows are, found 64 bytes at a time.
//!
//! Rows are mostly digits; finding each field's end byte by byte costs a mispredicted loop
//! exit per field. Instead each 64-byte block is classified at once (AVX-512 where the CPU
//! has it, else SSE2 on x86-64, a plain loop elsewhere) into bit masks: separators (space,
//! tab, newline), newlines, and bytes that cannot occur in a row of numbers (anything but
//! digits, `+ - . e E` and separators). [`Tokens`] turns each block's masks into the
//! positions of its events (the start of every field and every newline), in order, into
//! [`Events`], sixteen at a time without a branch per event. The row reader takes a row's
//! fields by their place among its events: it steps over the columns a run does not need
//! without looking at their bytes.

/// The masks of one 64-byte block: bit i describes byte i.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Block {
    separator: u64,
    newline: u64,
    stray: u64,
}

/// Positions of events (field starts and newlines) in order, appended a block at a time.
#[derive(Debug, Default)]
pub(super) struct Events {
    /// The positions; past `len`, room the next block writes into unconditionally.
    pos: Vec<usize>,
    len: usize,
    /// How many of the events held are newlines.
    newlines: usize,
}

impl Events {
    /// The events held.
    #[inline(always)]
    pub(super) fn as_slice(&self) -> &[usize] {
        &self.pos[..self.len]
    }

    /// The number of events held.
    #[inline(always)]
    pub(super) fn len(&self) -> usize {
        self.len
    }

    /// How many of the events held are newlines.
    #[inline(always)]
    pub(super) fn newlines(&self) -> usize {
        self.newlines
    }

    /// Drops the first `n` events, keeping the rest (`newlines` of which are newlines) in
    /// order.
    pub(super) fn consume(&mut self, n: usize, newlines: usize) {
        self.pos.copy_within(n..self.len, 0);
        self.len -= n;
        self.newlines = newlines;
    }

    /// Appends the positions of the set bits of `mask`, each plus `base`. Sixteen positions
    /// are written at a time whatever the count (so the loop's exit is mispredicted only for
    /// blocks of more than 16 events); those past the count are overwritten later.
    #[inline(always)]
    fn push_bits(&mut self, base: usize, mut mask: u64) {
        let count = mask.count_ones() as usize;
        if self.pos.len() < self.len + 64 + 16 {
            self.pos.resize(self.len + 64 + 16, 0);
        }
        let mut at = self.len;
        loop {
            let window: &mut [usize; 16] = (&mut self.pos[at..at + 16])
                .try_into()
                .expect("16 positions");
            for slot in window {
                *slot = base + mask.trailing_zeros() as usize;
                mask &= mask.wrapping_sub(1);
            }
            at += 16;
            if at >= self.len + count {
                break;
            }
        }
        self.len += count;
    }
}

/// The events of a text, a block at a time; see the module docs.
#[derive(Debug)]
pub(super) struct Tokens<'a> {
    text: &'a [u8],
    /// Start of the next block to classify.
    next: usize,
    /// Whether the byte before the next block is a separator (the text start counts as one).
    after_separator: bool,
    /// The first stray byte seen so far.
    first_stray: usize,
    /// The block classifier for this CPU.
    classify: fn(&[u8; 64]) -> Block,
}

impl<'a> Tokens<'a> {
    /// Tokens of `text`, from its start.
    pub(super) fn new(text: &'a [u8]) -> Tokens<'a> {
        Tokens {
            text,
            next: 0,
            after_separator: true,
            first_stray: usize::MAX,
            classify: classifier(),
        }
    }

    /// Appends the events of the next block to `events`; `false` past the end of the text.
    #[inline(always)]
    pub(super) fn push_block(&mut self, events: &mut Events) -> bool {
        let start = self.next;
        let Some(rest) = self.text.get(start..).filter(|r| !r.is_empty()) else {
            return false;
        };
        let block = match rest.first_chunk::<64>() {
            Some(full) => (self.classify)(full),
            None => {
                let mut padded = [b' '; 64];
                padded[..rest.len()].copy_from_slice(rest);
                (self.classify)(&padded)
            }
        };
        let field_starts = !block.separator & (block.separator << 1 | self.after_separator as u64);
        events.push_bits(start, field_starts | block.newline);
        events.newlines += block.newline.count_ones() as usize;
        self.after_separator = block.separator >> 63 == 1;
        if block.stray != 0 && self.first_stray == usize::MAX {
            self.first_stray = start + block.stray.trailing_zeros() as usize;
        }
        self.next = start + 64;
        true
    }

    /// The first byte seen that cannot be part of a row of numbers (in the blocks classified
    /// so far), if any.
    pub(super) fn first_stray(&self) -> Option<usize> {
        (self.first_stray != usize::MAX).then_some(self.first_stray)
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

    /// Every event of `text`, and the count of newlines among them, by [`Tokens`].
    fn all_events(text: &[u8]) -> (Vec<usize>, usize) {
        let mut t = Tokens::new(text);
        let mut events = Events::default();
        while t.push_block(&mut events) {}
        (events.as_slice().to_vec(), events.newlines())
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
            (events_by_bytes(text.as_bytes()), 9)
        );
        let odd = b" 1  22\n\n333 4444 55555 666666 7777777 88888888 999999999 1111111111 x";
        assert_eq!(all_events(odd), (events_by_bytes(odd), 2));
        assert_eq!(all_events(b""), (vec![], 0));
        // A block of one-byte fields: more events than one write of sixteen.
        let dense = "1 ".repeat(40) + "\n";
        assert_eq!(
            all_events(dense.as_bytes()),
            (events_by_bytes(dense.as_bytes()), 1)
        );
    }

    #[test]
    fn consumed_events_leave_the_rest_in_order() {
        let text = "1 2\n3 4\n5 6\n".repeat(10);
        let mut t = Tokens::new(text.as_bytes());
        let mut events = Events::default();
        assert!(t.push_block(&mut events));
        let all = events_by_bytes(text.as_bytes());
        assert_eq!(events.as_slice(), &all[..events.len()]);
        let held = events.len();
        assert_eq!(
            (held, events.newlines()),
            (48, 16),
            "16 rows in the first block"
        );
        events.consume(9, 13);
        assert_eq!(events.as_slice(), &all[9..held]);
        assert_eq!(events.newlines(), 13);
        while t.push_block(&mut events) {}
        assert_eq!(events.as_slice(), &all[9..]);
        assert_eq!(events.newlines(), 30 - 3);
    }

    #[test]
    fn reports_the_first_stray_byte() {
        let mut text = vec![b'1'; 200];
        text[150] = b'n';
        text[170] = 0;
        let stray = |text: &[u8]| {
            let mut t = Tokens::new(text);
            while t.push_block(&mut Events::default()) {}
            t.first_stray()
        };
        assert_eq!(stray(&text), Some(150));
        assert_eq!(stray(b"1 2\r\n"), Some(3));
        assert_eq!(stray(b"1 -2.5E+3\n"), None);
    }
}
