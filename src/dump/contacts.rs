//! Contact lists of the plough: `dump local` files in the layout of LIGGGHTS'
//! `compute NAME all pair/gran/local pos id force` (docs/ENGINES.md, "Contacts"), written by
//! the LIGGGHTS deck and by the built-in DEM alike, so both go through this one reader.
//!
//! ```text
//! ITEM: TIMESTEP
//! 4200
//! ITEM: NUMBER OF ENTRIES
//! 276
//! ITEM: BOX BOUNDS ff fm pp
//! 0 20                         three lines, not used here
//! ITEM: ENTRIES c_NAME[1] … c_NAME[12]
//! x1 y1 z1 x2 y2 z2 id1 id2 periodic fx fy fz
//! ```
//!
//! One entry per contact: both atoms' positions, their ids, a periodic-image flag, and the
//! force on atom 1 from atom 2 (checked on LIGGGHTS 3.8: its sum over the contacts of the
//! plough's atoms is the dumps' force on them, see docs/ENGINES.md). A file may hold several
//! frames; trailing blanks (LIGGGHTS) are allowed. A file whose `ITEM: ENTRIES` line is not
//! twelve columns `c_NAME[1]` … `c_NAME[12]` of one compute is not a contact list
//! ([`read_file`] returns `Ok(None)`); a contact list with a bad line is an error naming the
//! file and the line.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Columns of an entry.
pub const COLUMNS: usize = 12;

/// The compute name the LIGGGHTS deck and the built-in DEM use.
pub const COMPUTE: &str = "contacts";

/// One contact: atom 1, atom 2 and the force on atom 1 from atom 2 (dump axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub pos: [[f64; 3]; 2],
    pub id: [u64; 2],
    pub force: [f64; 3],
}

/// The contacts of one timestep.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactFrame {
    pub timestep: u64,
    pub contacts: Vec<Contact>,
}

/// A contact list that cannot be read.
#[derive(Debug, thiserror::Error)]
#[error("{path}:{line}: {message}")]
pub struct ContactError {
    pub path: String,
    pub line: usize,
    pub message: String,
}

/// Whether `line` is an `ITEM: ENTRIES` line of `c_NAME[1]` … `c_NAME[12]`.
pub fn is_contact_header(line: &str) -> bool {
    let Some(names) = line.trim_end().strip_prefix("ITEM: ENTRIES ") else {
        return false;
    };
    let names: Vec<&str> = names.split_whitespace().collect();
    let Some(first) = names.first().and_then(|n| n.strip_suffix("[1]")) else {
        return false;
    };
    first.starts_with("c_")
        && names.len() == COLUMNS
        && (0..COLUMNS).all(|k| names[k] == format!("{first}[{}]", k + 1))
}

/// The frames of the contact list at `path`; `None` when the file is not one.
pub fn read_file(path: &Path) -> Result<Option<Vec<ContactFrame>>, ContactError> {
    let err = |line: usize, message: String| ContactError {
        path: path.display().to_string(),
        line,
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(0, e.to_string()))?;
    let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l.trim_end()));
    let mut frames = Vec::new();
    while let Some((n, item)) = lines.next() {
        if item.is_empty() && frames.is_empty() {
            continue;
        }
        if item != "ITEM: TIMESTEP" {
            return match frames.is_empty() {
                true => Ok(None),
                false => Err(err(n, format!("expected `ITEM: TIMESTEP`, found `{item}`"))),
            };
        }
        let mut next = |what: &str| {
            lines
                .next()
                .ok_or_else(|| err(n, format!("the frame ends before {what}")))
        };
        let (ln, step) = next("its timestep")?;
        let timestep = number::<u64>(step, "a timestep").map_err(|m| err(ln, m))?;
        let (ln, count_item) = next("`ITEM: NUMBER OF ENTRIES`")?;
        if count_item != "ITEM: NUMBER OF ENTRIES" {
            return match frames.is_empty() {
                true => Ok(None),
                false => Err(err(ln, "expected `ITEM: NUMBER OF ENTRIES`".into())),
            };
        }
        let (ln, count) = next("the entry count")?;
        let count = number::<usize>(count, "an entry count").map_err(|m| err(ln, m))?;
        let (ln, bounds) = next("`ITEM: BOX BOUNDS`")?;
        if !bounds.starts_with("ITEM: BOX BOUNDS") {
            return Err(err(ln, "expected `ITEM: BOX BOUNDS`".into()));
        }
        for _ in 0..3 {
            next("the box bounds")?;
        }
        let (ln, header) = next("`ITEM: ENTRIES`")?;
        if !is_contact_header(header) {
            return match frames.is_empty() {
                true => Ok(None),
                false => Err(err(
                    ln,
                    "not the first frame's `ITEM: ENTRIES` layout".into(),
                )),
            };
        }
        let mut contacts = Vec::with_capacity(count);
        for _ in 0..count {
            let (ln, row) = next("all its entries")?;
            contacts.push(parse_row(row).map_err(|m| err(ln, m))?);
        }
        frames.push(ContactFrame { timestep, contacts });
    }
    Ok((!frames.is_empty()).then_some(frames))
}

/// A header line's integer; the error says the line is not `what`.
fn number<T: std::str::FromStr>(line: &str, what: &str) -> Result<T, String> {
    line.trim()
        .parse::<T>()
        .map_err(|_| format!("`{line}` is not {what}"))
}

/// One entry's twelve numbers.
fn parse_row(row: &str) -> Result<Contact, String> {
    let mut v = [0.0; COLUMNS];
    let mut fields = row.split_whitespace();
    for (k, slot) in v.iter_mut().enumerate() {
        let f = fields
            .next()
            .ok_or_else(|| format!("{k} values where an entry has {COLUMNS}"))?;
        *slot = f
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("`{f}` (column {}) is not a finite number", k + 1))?;
    }
    if fields.next().is_some() {
        return Err(format!("more than {COLUMNS} values in an entry"));
    }
    let id = |x: f64| {
        (x >= 1.0 && x.fract() == 0.0 && x < 2f64.powi(53))
            .then_some(x as u64)
            .ok_or_else(|| format!("`{x}` is not an atom id"))
    };
    Ok(Contact {
        pos: [[v[0], v[1], v[2]], [v[3], v[4], v[5]]],
        id: [id(v[6])?, id(v[7])?],
        force: [v[9], v[10], v[11]],
    })
}

/// The contact lists among `dir`'s files (names sorted), each file's frames; files that are
/// not contact lists are left out.
pub fn read_dir(dir: &Path) -> Result<Vec<(PathBuf, Vec<ContactFrame>)>, ContactError> {
    use rayon::prelude::*;
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| ContactError {
            path: dir.display().to_string(),
            line: 0,
            message: e.to_string(),
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && looks_local(p))
        .collect();
    paths.sort();
    let read: Vec<_> = paths
        .into_par_iter()
        .map(|p| read_file(&p).map(|f| f.map(|f| (p, f))))
        .collect::<Result<_, _>>()?;
    Ok(read.into_iter().flatten().collect())
}

/// Whether the start of the file at `path` is a `dump local` header.
fn looks_local(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 256];
    let Ok(mut f) = std::fs::File::open(path) else {
        return false;
    };
    let n = f.read(&mut head).unwrap_or(0);
    memchr::memmem::find(&head[..n], b"ITEM: NUMBER OF ENTRIES").is_some()
}

/// The text of one frame of a contact list, in LIGGGHTS' style (`%g` bounds, a blank after
/// every value), values as given.
pub fn render(timestep: u64, lo: [f64; 3], hi: [f64; 3], flags: &str, c: &[Contact]) -> String {
    let mut s = String::with_capacity(c.len() * 100 + 400);
    let _ = write!(
        s,
        "ITEM: TIMESTEP\n{timestep}\nITEM: NUMBER OF ENTRIES\n{}\nITEM: BOX BOUNDS {flags}\n",
        c.len()
    );
    for a in 0..3 {
        let _ = writeln!(s, "{} {}", lo[a], hi[a]);
    }
    s.push_str("ITEM: ENTRIES");
    for k in 1..=COLUMNS {
        let _ = write!(s, " c_{COMPUTE}[{k}]");
    }
    s.push_str(" \n");
    for e in c {
        for v in e.pos.iter().flatten() {
            let _ = write!(s, "{v} ");
        }
        let _ = write!(s, "{} {} 0 ", e.id[0], e.id[1]);
        for v in e.force {
            let _ = write!(s, "{v} ");
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contact() -> Contact {
        Contact {
            pos: [[1.5, 0.25, 0.0], [2.0, 0.5, 0.0]],
            id: [7, 30],
            force: [-3.5, 1.25e-3, 0.0],
        }
    }

    #[test]
    fn a_rendered_list_reads_back() {
        let dir = tempfile::tempdir().unwrap();
        let mut text = render(200, [0.0; 3], [20.0, 12.5, 0.5], "ff fm pp", &[contact()]);
        text.push_str(&render(400, [0.0; 3], [20.0, 12.5, 0.5], "ff fm pp", &[]));
        std::fs::write(dir.path().join("contacts.txt"), &text).unwrap();
        std::fs::write(dir.path().join("log.txt"), "ITEM: TIMESTEP\n").unwrap();
        let read = read_dir(dir.path()).unwrap();
        assert_eq!(read.len(), 1);
        let frames = &read[0].1;
        assert_eq!(frames.len(), 2);
        assert_eq!((frames[0].timestep, frames[1].timestep), (200, 400));
        assert_eq!(frames[0].contacts, vec![contact()]);
        assert!(frames[1].contacts.is_empty());
    }

    #[test]
    fn the_header_must_be_one_computes_twelve_columns() {
        let cols = |n: usize, name: &str| {
            let c: Vec<String> = (1..=n).map(|k| format!("c_{name}[{k}]")).collect();
            format!("ITEM: ENTRIES {} ", c.join(" "))
        };
        assert!(is_contact_header(&cols(12, "pc")));
        assert!(!is_contact_header(&cols(6, "pc")));
        assert!(!is_contact_header(&cols(13, "pc")));
        assert!(!is_contact_header("ITEM: ENTRIES id1 id2 fx fy"));
    }

    #[test]
    fn a_bad_entry_names_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.txt");
        let text = render(0, [0.0; 3], [1.0; 3], "ff ff pp", &[contact(), contact()]);
        std::fs::write(&path, text.replacen("-3.5", "nan", 1)).unwrap();
        let e = read_file(&path).unwrap_err();
        assert_eq!(e.line, 10, "{e}");
        assert!(e.to_string().contains("column 10"), "{e}");
        std::fs::write(
            &path,
            render(0, [0.0; 3], [1.0; 3], "ff ff pp", &[]) + "ITEM: X\n",
        )
        .unwrap();
        assert!(read_file(&path).unwrap_err().to_string().contains(":10:"));
    }
}
