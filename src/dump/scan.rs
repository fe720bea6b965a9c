//! The cheap scan of one dump stream: where each frame starts, its timestep, line and length,
//! without parsing rows (LAMMPS `Reader::skip()`, chemfiles' frame offsets). Headers are
//! parsed in full (so a missing column is found here); rows are only counted, by newlines,
//! in a reused buffer, so memory stays bounded by the buffer whatever the file's size. The
//! scan works on any `BufRead` (a file, a gzip decoder, bytes in memory); it opens nothing.

use super::columns::Wanted;
use super::error::{ParseError, ParseErrorKind};
use super::header::{MAX_HEADER_LINES, describe, parse_header};
use super::rows::Layout;
use std::io::{self, BufRead, Read};

/// Where one frame lies in a stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameIndex {
    pub timestep: u64,
    /// Byte offset of its first header line, and its length in bytes (header and rows).
    pub offset: u64,
    pub len: u64,
    /// Line number (1-based) of its first header line.
    pub line: u64,
    pub natoms: u64,
    /// Found by [`scan_first`]: taken to be its file's only frame, to the end of the file
    /// (the reader checks that no second frame follows).
    pub whole_file: bool,
}

/// The frames found in one stream.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StreamScan {
    /// Complete frames, in stream order (timesteps strictly increasing).
    pub frames: Vec<FrameIndex>,
    /// The stream ended inside a last frame: why, and that frame's timestep when its header
    /// was complete.
    pub truncated: Option<(ParseError, Option<u64>)>,
    /// Bytes of text in the stream.
    pub bytes: u64,
}

/// Why a scan stopped.
#[derive(Debug, thiserror::Error)]
pub enum ScanError {
    #[error(transparent)]
    Parse(#[from] ParseError),
    #[error(transparent)]
    Io(#[from] io::Error),
}

/// The longest header line read (a binary file may hold no newline at all).
const MAX_LINE: u64 = 1 << 16;

/// Scans `reader` to its end. A stream cut inside a frame (including a gzip stream cut
/// short) is reported in [`StreamScan::truncated`], not as an error.
pub fn scan(mut reader: impl BufRead) -> Result<StreamScan, ScanError> {
    let mut out = StreamScan::default();
    let (mut offset, mut line) = (0u64, 1u64);
    let mut head = Vec::new();
    loop {
        let natoms_prev = out.frames.last().map(|f| f.natoms);
        let header = match read_header(&mut reader, &mut head, line, natoms_prev) {
            Ok(Some(h)) => h,
            Ok(None) => break,
            Err(e) => return truncation(out, e, None, offset + head.len() as u64),
        };
        let atoms_line = line + header.lines - 1;
        Layout::new(&header.columns, &Wanted::default())
            .map_err(|k| ParseError::new(atoms_line, k))?;
        if let Some(prev) = out.frames.last()
            && header.timestep <= prev.timestep
        {
            let kind = ParseErrorKind::TimestepOrder {
                previous: prev.timestep,
                this: header.timestep,
            };
            return Err(ParseError::new(line, kind).into());
        }
        let rows_line = line + header.lines;
        let rows = match skip_rows(&mut reader, header.natoms, rows_line) {
            Ok(bytes) => bytes,
            Err(e) => return truncation(out, e, Some(header.timestep), offset),
        };
        let len = header.len as u64 + rows;
        out.frames.push(FrameIndex {
            timestep: header.timestep,
            offset,
            len,
            line,
            natoms: header.natoms,
            whole_file: false,
        });
        offset += len;
        line = rows_line + header.natoms;
    }
    out.bytes = offset + head.len() as u64;
    Ok(out)
}

/// The first frame's header of a stream of `len` bytes, that frame taken to run to the end
/// of the stream (for a file named by its timestep, which LAMMPS writes one frame to: the
/// rows are then not counted here, saving a pass over the file; the reader checks).
pub fn scan_first(mut reader: impl BufRead, len: u64) -> Result<StreamScan, ScanError> {
    let mut head = Vec::new();
    let header = match read_header(&mut reader, &mut head, 1, None) {
        Ok(Some(h)) => h,
        Ok(None) => return Ok(StreamScan::default()),
        Err(e) => return truncation(StreamScan::default(), e, None, head.len() as u64),
    };
    Layout::new(&header.columns, &Wanted::default())
        .map_err(|k| ParseError::new(header.lines, k))?;
    Ok(StreamScan {
        frames: vec![FrameIndex {
            timestep: header.timestep,
            offset: 0,
            len,
            line: 1,
            natoms: header.natoms,
            whole_file: true,
        }],
        truncated: None,
        bytes: len,
    })
}

/// Ends a scan at a truncation (kept in the result) or another error (returned).
fn truncation(
    mut out: StreamScan,
    e: ScanError,
    timestep: Option<u64>,
    bytes: u64,
) -> Result<StreamScan, ScanError> {
    match e {
        ScanError::Parse(p) if p.is_truncation() => {
            out.truncated = Some((p, timestep));
            out.bytes = bytes;
            Ok(out)
        }
        e => Err(e),
    }
}

/// Reads one header into `head`; `None` at the end of the stream (blank space allowed).
/// `prev_natoms`: the atom count of the frame before, when a line that is not a header
/// means that frame had more rows than it said.
fn read_header(
    reader: &mut impl BufRead,
    head: &mut Vec<u8>,
    line: u64,
    prev_natoms: Option<u64>,
) -> Result<Option<super::header::Header>, ScanError> {
    head.clear();
    for k in 0..MAX_HEADER_LINES {
        let start = head.len();
        let got = read_eof_aware(reader.by_ref().take(MAX_LINE), head)?;
        let text = &head[start..];
        if got == 0 || !text.ends_with(b"\n") {
            if got as u64 == MAX_LINE {
                let kind = ParseErrorKind::Header {
                    expected: "a header line (at most 64 KiB)",
                    found: describe(&text[..80.min(text.len())]),
                };
                return Err(ParseError::new(line + k as u64, kind).into());
            }
            if head.iter().all(u8::is_ascii_whitespace) {
                return Ok(None);
            }
            break;
        }
        if k == 0
            && let Some(expected) = prev_natoms
            && !text.starts_with(b"ITEM:")
            && !text.iter().all(u8::is_ascii_whitespace)
        {
            let kind = ParseErrorKind::TooManyRows { expected };
            return Err(ParseError::new(line, kind).into());
        }
        if text.starts_with(b"ITEM: ATOMS") {
            break;
        }
    }
    Ok(Some(parse_header(head, line)?))
}

/// `read_until` a newline; a gzip stream cut short counts as the end of the text.
fn read_eof_aware(mut r: impl BufRead, buf: &mut Vec<u8>) -> io::Result<usize> {
    let start = buf.len();
    match r.read_until(b'\n', buf) {
        Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => Ok(buf.len() - start),
        other => other,
    }
}

/// Skips `n` rows (counting newlines); returns their bytes. A row that starts a header
/// (`ITEM:`) means the frame has fewer rows than it says.
fn skip_rows(reader: &mut impl BufRead, n: u64, first_line: u64) -> Result<u64, ScanError> {
    let mut left = n;
    let mut bytes = 0u64;
    let mut line_start = true;
    while left > 0 {
        let buf = match reader.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => &[][..],
            Err(e) => return Err(e.into()),
        };
        let found = n - left;
        if buf.is_empty() {
            let kind = ParseErrorKind::Truncated { expected: n, found };
            return Err(ParseError::new(first_line + found, kind).into());
        }
        if line_start && buf[0] == b'I' {
            bytes += check_item_row(reader, n, found, first_line)?;
            left -= 1;
            continue;
        }
        let (used, rows) = count_rows(buf, left);
        left -= rows;
        line_start = buf[used - 1] == b'\n';
        reader.consume(used);
        bytes += used as u64;
    }
    Ok(bytes)
}

/// Counts up to `left` newlines in `buf`: (bytes used, rows ended). Stops before a row
/// that starts with `I`, for [`check_item_row`].
fn count_rows(buf: &[u8], left: u64) -> (usize, u64) {
    let mut rows = 0;
    for p in memchr::memchr_iter(b'\n', buf) {
        rows += 1;
        if rows == left || buf.get(p + 1) == Some(&b'I') {
            return (p + 1, rows);
        }
    }
    (buf.len(), rows)
}

/// A row starting with `I`: an error if it is a header line, else its length.
fn check_item_row(
    reader: &mut impl BufRead,
    n: u64,
    found: u64,
    first_line: u64,
) -> Result<u64, ScanError> {
    let mut row = Vec::new();
    let got = read_eof_aware(reader.by_ref().take(MAX_LINE), &mut row)?;
    let line = first_line + found;
    if row.starts_with(b"ITEM:") {
        let kind = ParseErrorKind::TooFewRows { expected: n, found };
        return Err(ParseError::new(line, kind).into());
    }
    if !row.ends_with(b"\n") {
        let kind = ParseErrorKind::Truncated { expected: n, found };
        return Err(ParseError::new(line, kind).into());
    }
    Ok(got as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(step: u64, rows: &[&str]) -> String {
        format!(
            "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS pp pp pp\n\
             0 1\n0 1\n0 1\nITEM: ATOMS id x y\n{}",
            rows.len(),
            rows.iter().map(|r| format!("{r}\n")).collect::<String>()
        )
    }

    fn scan_str(s: &str) -> Result<StreamScan, ScanError> {
        // A tiny buffer puts row and header boundaries across refills.
        scan(io::BufReader::with_capacity(7, s.as_bytes()))
    }

    #[test]
    fn finds_every_frame() {
        let a = frame(0, &["1 0 0", "2 1 1"]);
        let b = frame(1000, &["2 1 1", "1 0.5 0.5", "3 0 0"]);
        let s = scan_str(&format!("{a}{b}")).unwrap();
        assert_eq!(s.frames.len(), 2);
        assert_eq!(s.frames[0].len as usize, a.len());
        assert_eq!(s.frames[1].offset as usize, a.len());
        assert_eq!((s.frames[1].line, s.frames[1].natoms), (12, 3));
        assert_eq!(s.bytes as usize, a.len() + b.len());
        assert!(s.truncated.is_none());
    }

    #[test]
    fn reports_a_truncated_last_frame() {
        let a = frame(0, &["1 0 0", "2 1 1"]);
        let b = frame(10, &["1 0 0", "2 1 1"]);
        let text = format!("{a}{b}");
        for cut in [a.len() + 10, text.len() - 3, text.len() - 1] {
            let s = scan_str(&text[..cut]).unwrap();
            assert_eq!(s.frames.len(), 1, "cut at {cut}");
            let (e, step) = s.truncated.unwrap();
            assert!(e.is_truncation());
            assert_eq!(step, (cut > a.len() + 60).then_some(10), "cut at {cut}");
        }
        let s = scan_str("").unwrap();
        assert!(s.frames.is_empty() && s.truncated.is_none());
    }

    #[test]
    fn counts_that_disagree_are_errors_at_the_right_line() {
        let a = frame(0, &["1 0 0", "2 1 1"]);
        let more = a.replace("ATOMS\n2\n", "ATOMS\n1\n");
        let b = frame(5, &["1 0 0"]);
        let e = scan_str(&format!("{more}{b}")).unwrap_err().to_string();
        assert!(
            e.starts_with("line 11:") && e.contains("one more atom row"),
            "{e}"
        );
        let fewer = a.replace("ATOMS\n2\n", "ATOMS\n3\n");
        let e = scan_str(&format!("{fewer}{b}")).unwrap_err().to_string();
        assert!(
            e.starts_with("line 12:") && e.contains("after 2 rows"),
            "{e}"
        );
    }

    #[test]
    fn timesteps_must_increase_within_a_stream() {
        let a = frame(100, &["1 0 0"]);
        let e = scan_str(&format!("{a}{}", frame(50, &["1 0 0"]))).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("line 11: timestep 50 follows timestep 100"),
            "{e}"
        );
        let e = scan_str(&format!("{a}{a}")).unwrap_err();
        assert!(
            e.to_string().contains("timestep 100 follows timestep 100"),
            "{e}"
        );
    }

    #[test]
    fn absurd_counts_and_binary_data() {
        let a = frame(0, &["1 0 0"]).replace("ATOMS\n1\n", "ATOMS\n1000000000000000\n");
        let s = scan_str(&a).unwrap();
        assert!(s.frames.is_empty() && s.truncated.is_some());
        let e = scan_str("\u{1}\u{2}binary\0\0\0").unwrap_err().to_string();
        assert!(e.contains("binary"), "{e}");
        let e = scan(&vec![0u8; 200_000][..]).unwrap_err().to_string();
        assert!(e.contains("binary"), "{e}");
    }
}
