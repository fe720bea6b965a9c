//! The header of one `dump custom` frame, parsed with nom line by line:
//!
//! ```text
//! ITEM: UNITS / ITEM: TIME        (optional, LAMMPS `dump_modify units/time yes`)
//! ITEM: TIMESTEP                  then the step
//! ITEM: NUMBER OF ATOMS           then the count
//! ITEM: BOX BOUNDS [xy xz yz] ff fm pp
//! lo hi [tilt]                    three lines; a triclinic x line holds the bounding box
//! ITEM: ATOMS id type x y ...     column names
//! ```
//!
//! Trailing blanks (LIGGGHTS) and `\r` are allowed on every line; numbers may be `%g` or `%e`.

use super::error::{ParseError, ParseErrorKind};
use super::frame::{Boundary, SimBox};
use nom::bytes::complete::{tag, take_till1};
use nom::character::complete::{space0, space1, u64 as dec_u64};
use nom::combinator::{all_consuming, map_res, opt};
use nom::multi::many1;
use nom::sequence::{delimited, preceded, terminated};
use nom::{IResult, Parser};

/// The header of a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    pub timestep: u64,
    pub natoms: u64,
    pub sim_box: SimBox,
    pub columns: Vec<String>,
    /// Number of header lines, and their length in bytes.
    pub lines: u64,
    pub len: usize,
}

/// The most lines a header may hold (the optional UNITS and TIME items included).
pub const MAX_HEADER_LINES: usize = 13;

/// Parses the header at the start of `bytes`; `first_line` is the line number of its first
/// line, for errors. A header cut short by the end of `bytes` is a truncation.
pub fn parse_header(bytes: &[u8], first_line: u64) -> Result<Header, ParseError> {
    let mut lines = Lines {
        bytes,
        pos: 0,
        line: first_line,
    };
    let mut item = lines.next()?;
    while item == b"ITEM: UNITS" || item == b"ITEM: TIME" {
        lines.next()?;
        item = lines.next()?;
    }
    lines.expect(item, "`ITEM: TIMESTEP`", |l| item_line("ITEM: TIMESTEP", l))?;
    let timestep = lines.parse_next("a timestep (an unsigned integer)", number_line)?;
    let count_item = lines.next()?;
    lines.expect(count_item, "`ITEM: NUMBER OF ATOMS`", |l| {
        item_line("ITEM: NUMBER OF ATOMS", l)
    })?;
    let natoms = lines.parse_next("an atom count (an unsigned integer)", number_line)?;
    let (triclinic, boundary) = lines.parse_next("`ITEM: BOX BOUNDS` and flags", box_item)?;
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    let mut tilt = [0.0; 3];
    for a in 0..3 {
        let expected = if triclinic {
            "`lo_bound hi_bound tilt` (finite numbers)"
        } else {
            "`lo hi` (finite numbers)"
        };
        let (l, h, t) = lines.parse_next(expected, |i| bounds_line(i, triclinic))?;
        (lo[a], hi[a], tilt[a]) = (l, h, t);
    }
    let columns = lines.parse_next("`ITEM: ATOMS` and column names", atoms_item)?;
    let sim_box = make_box(lo, hi, triclinic.then_some(tilt), boundary);
    Ok(Header {
        timestep,
        natoms,
        sim_box,
        columns,
        lines: lines.line - first_line,
        len: lines.pos,
    })
}

/// Converts a header's bounds to the box: a triclinic x (y) line holds the bounding box,
/// whose extent includes the tilts (LAMMPS `dump custom`, Howto triclinic).
fn make_box(
    mut lo: [f64; 3],
    mut hi: [f64; 3],
    tilt: Option<[f64; 3]>,
    boundary: [(Boundary, Boundary); 3],
) -> SimBox {
    if let Some([xy, xz, yz]) = tilt {
        lo[0] -= 0f64.min(xy).min(xz).min(xy + xz);
        hi[0] -= 0f64.max(xy).max(xz).max(xy + xz);
        lo[1] -= 0f64.min(yz);
        hi[1] -= 0f64.max(yz);
    }
    SimBox {
        lo,
        hi,
        tilt,
        boundary,
    }
}

/// Header lines, trimmed of trailing blanks and `\r`, with their line numbers.
struct Lines<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: u64,
}

impl<'a> Lines<'a> {
    /// The next line, or a truncation error at the end of the text.
    fn next(&mut self) -> Result<&'a [u8], ParseError> {
        let rest = &self.bytes[self.pos..];
        let Some(end) = memchr::memchr(b'\n', rest) else {
            let found = describe(rest);
            let kind = if found.starts_with("binary") {
                ParseErrorKind::Header {
                    expected: "a dump header line",
                    found,
                }
            } else {
                ParseErrorKind::TruncatedHeader
            };
            return Err(ParseError::new(self.line, kind));
        };
        self.pos += end + 1;
        self.line += 1;
        let mut line = &rest[..end];
        while let [head @ .., b' ' | b'\t' | b'\r'] = line {
            line = head;
        }
        Ok(line)
    }

    /// Checks `line` (the one last read) with `parser`.
    fn expect<O>(
        &self,
        line: &[u8],
        expected: &'static str,
        parser: impl FnMut(&[u8]) -> IResult<&[u8], O>,
    ) -> Result<O, ParseError> {
        match all_consuming(parser).parse(line) {
            Ok((_, out)) => Ok(out),
            Err(_) => Err(ParseError::new(
                self.line - 1,
                ParseErrorKind::Header {
                    expected,
                    found: describe(line),
                },
            )),
        }
    }

    /// Reads the next line and parses it with `parser`.
    fn parse_next<O>(
        &mut self,
        expected: &'static str,
        parser: impl FnMut(&[u8]) -> IResult<&[u8], O>,
    ) -> Result<O, ParseError> {
        let line = self.next()?;
        self.expect(line, expected, parser)
    }
}

/// A line quoted for an error message: its start, or a note that it is binary data.
pub fn describe(line: &[u8]) -> String {
    if line
        .iter()
        .any(|&b| b == 0 || (b < 0x20 && b != b'\t') || b == 0x7f)
    {
        return "binary data (not a text dump)".to_string();
    }
    let text = String::from_utf8_lossy(&line[..line.len().min(60)]);
    let more = if line.len() > 60 { "…" } else { "" };
    format!("`{text}{more}`")
}

fn item_line<'a>(name: &'static str, i: &'a [u8]) -> IResult<&'a [u8], ()> {
    terminated(tag(name), space0).map(|_| ()).parse(i)
}

fn number_line(i: &[u8]) -> IResult<&[u8], u64> {
    delimited(space0, dec_u64, space0).parse(i)
}

fn word(i: &[u8]) -> IResult<&[u8], &[u8]> {
    take_till1(|b: u8| b == b' ' || b == b'\t').parse(i)
}

/// A finite number, `%g` or `%e`.
fn real(i: &[u8]) -> IResult<&[u8], f64> {
    map_res(word, |w: &[u8]| match fast_float2::parse::<f64, _>(w) {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(()),
    })
    .parse(i)
}

/// Boundary flags (low, high) of the three axes.
type Flags = [(Boundary, Boundary); 3];

/// `ITEM: BOX BOUNDS [xy xz yz] f1 f2 f3`: (triclinic, boundary flags).
fn box_item(i: &[u8]) -> IResult<&[u8], (bool, Flags)> {
    let (i, _) = tag("ITEM: BOX BOUNDS").parse(i)?;
    let (i, tri) = opt(preceded(space1, tag("xy xz yz"))).parse(i)?;
    let (i, f0) = preceded(space1, flag_pair).parse(i)?;
    let (i, f1) = preceded(space1, flag_pair).parse(i)?;
    let (i, f2) = preceded(space1, flag_pair).parse(i)?;
    let (i, _) = space0(i)?;
    Ok((i, (tri.is_some(), [f0, f1, f2])))
}

/// Two boundary letters, e.g. `fm`.
fn flag_pair(i: &[u8]) -> IResult<&[u8], (Boundary, Boundary)> {
    map_res(word, |w: &[u8]| match w {
        [l, h] => Ok((flag(*l)?, flag(*h)?)),
        _ => Err(()),
    })
    .parse(i)
}

fn flag(b: u8) -> Result<Boundary, ()> {
    match b {
        b'p' => Ok(Boundary::Periodic),
        b'f' => Ok(Boundary::Fixed),
        b's' => Ok(Boundary::Shrink),
        b'm' => Ok(Boundary::ShrinkMin),
        _ => Err(()),
    }
}

/// `lo hi` or, triclinic, `lo_bound hi_bound tilt`.
fn bounds_line(i: &[u8], triclinic: bool) -> IResult<&[u8], (f64, f64, f64)> {
    let (i, lo) = preceded(space0, real).parse(i)?;
    let (i, hi) = preceded(space1, real).parse(i)?;
    let (i, tilt) = if triclinic {
        preceded(space1, real).parse(i)?
    } else {
        (i, 0.0)
    };
    let (i, _) = space0(i)?;
    Ok((i, (lo, hi, tilt)))
}

/// `ITEM: ATOMS name name ...`.
fn atoms_item(i: &[u8]) -> IResult<&[u8], Vec<String>> {
    let (i, _) = tag("ITEM: ATOMS").parse(i)?;
    let (i, names) = many1(preceded(space1, word)).parse(i)?;
    let (i, _) = space0(i)?;
    let names = names
        .into_iter()
        .map(|n| String::from_utf8_lossy(n).into_owned())
        .collect();
    Ok((i, names))
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIGGGHTS: &str = "ITEM: TIMESTEP\n20500\nITEM: NUMBER OF ATOMS\n3\n\
        ITEM: BOX BOUNDS ff fm pp\n-0.5 60\n0 40\n-0.5 0.5\nITEM: ATOMS id type x y z \n";

    #[test]
    fn liggghts_header() {
        let h = parse_header(LIGGGHTS.as_bytes(), 1).unwrap();
        assert_eq!((h.timestep, h.natoms, h.lines), (20500, 3, 9));
        assert_eq!(h.len, LIGGGHTS.len());
        assert_eq!(h.columns, ["id", "type", "x", "y", "z"]);
        assert_eq!(h.sim_box.lo, [-0.5, 0.0, -0.5]);
        assert_eq!(h.sim_box.hi, [60.0, 40.0, 0.5]);
        assert_eq!(
            h.sim_box.boundary[1],
            (Boundary::Fixed, Boundary::ShrinkMin)
        );
        assert!(h.sim_box.periodic(2) && !h.sim_box.periodic(0));
    }

    #[test]
    fn triclinic_header_converts_the_bounding_box() {
        let text = "ITEM: UNITS\nlj\nITEM: TIME\n0.5\nITEM: TIMESTEP\n7\nITEM: NUMBER OF ATOMS\n0\n\
            ITEM: BOX BOUNDS xy xz yz pp pp pp\n\
            -1.5000000000000000e+00 6.2000000000000000e+01 2.0000000000000000e+00\n\
            0 40.5 -1\n-0.5 0.5 0.5\nITEM: ATOMS id x y\r\n";
        let h = parse_header(text.as_bytes(), 11).unwrap();
        assert_eq!(h.lines, 13);
        assert_eq!(h.sim_box.tilt, Some([2.0, -1.0, 0.5]));
        assert_eq!(h.sim_box.lo, [-0.5, 0.0, -0.5]);
        assert_eq!(h.sim_box.hi, [60.0, 40.0, 0.5]);
    }

    #[test]
    fn errors_name_the_line_and_what_was_found() {
        let bad = LIGGGHTS.replace("fm", "fx");
        let e = parse_header(bad.as_bytes(), 1).unwrap_err();
        assert_eq!(e.line, 5);
        assert!(e.to_string().contains("BOX BOUNDS"), "{e}");
        let bad = LIGGGHTS.replace("\n0 40\n", "\n0 nan\n");
        assert_eq!(parse_header(bad.as_bytes(), 1).unwrap_err().line, 7);
        let bad = LIGGGHTS.replace("\n3\n", "\n-3\n");
        assert_eq!(parse_header(bad.as_bytes(), 1).unwrap_err().line, 4);
        let e = parse_header(b"\x7fELF\x02\x01\x01\0\0\n", 1).unwrap_err();
        assert!(e.to_string().contains("binary"), "{e}");
        let e = parse_header(&LIGGGHTS.as_bytes()[..40], 1).unwrap_err();
        assert!(e.is_truncation(), "{e}");
        let huge = LIGGGHTS.replace("\n20500\n", "\n99999999999999999999999\n");
        assert_eq!(parse_header(huge.as_bytes(), 1).unwrap_err().line, 2);
    }
}
