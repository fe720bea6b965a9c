//! Files of a dump directory grouped into families by name, digits taken out
//! (`plough.20500.0.txt` → `plough.#.#.txt`), and what a family holds, judged from the first
//! bytes of its files (pure functions over names and bytes).

use super::columns::Wanted;
use super::header::parse_header;
use super::rows::Layout;

/// The family of a file name: each run of digits becomes `#`.
pub fn family_name(file_name: &str) -> String {
    let mut out = String::with_capacity(file_name.len());
    let mut in_digits = false;
    for c in file_name.chars() {
        if c.is_ascii_digit() {
            if !in_digits {
                out.push('#');
            }
            in_digits = true;
        } else {
            out.push(c);
            in_digits = false;
        }
    }
    out
}

/// What the start of a file holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Content {
    /// A `dump custom` of atoms with ids and positions.
    AtomDump,
    /// An atom dump whose columns cannot place atoms (`line: why`).
    AtomDumpWithoutPositions(String),
    /// A `dump local` (contacts, bonds: `ITEM: NUMBER OF ENTRIES`).
    LocalDump,
    /// Anything else (logs, scene files, binary files).
    Other,
}

impl Content {
    /// A short description for the list of skipped families.
    pub fn describe(&self) -> String {
        match self {
            Content::AtomDump => "atom dump".into(),
            Content::AtomDumpWithoutPositions(why) => format!("atom dump without positions: {why}"),
            Content::LocalDump => "dump local".into(),
            Content::Other => "not a dump".into(),
        }
    }
}

/// Classifies the first bytes `head` of a (decompressed) file.
pub fn classify(head: &[u8]) -> Content {
    match parse_header(head, 1) {
        Ok(h) => match Layout::new(&h.columns, &Wanted::default()) {
            Ok(_) => Content::AtomDump,
            Err(why) => Content::AtomDumpWithoutPositions(format!("{}: {why}", h.lines)),
        },
        Err(_) if memchr::memmem::find(head, b"ITEM: NUMBER OF ENTRIES").is_some() => {
            Content::LocalDump
        }
        Err(_) => Content::Other,
    }
}

/// Whether `name` matches the shell-style `pattern` (`*`, `?`; no path separators).
pub fn glob_match(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    let (mut pi, mut ni) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while ni < n.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == n[ni]) {
            pi += 1;
            ni += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some((pi, ni));
            pi += 1;
        } else if let Some((sp, sn)) = star {
            pi = sp + 1;
            ni = sn + 1;
            star = Some((sp, sn + 1));
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|&c| c == '*')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn families_take_digits_out() {
        assert_eq!(family_name("plough.20500.0.txt"), "plough.#.#.txt");
        assert_eq!(family_name("dump.0"), "dump.#");
        assert_eq!(family_name("d2.1000.gz"), "d#.#.gz");
        assert_eq!(family_name("scene.toml"), "scene.toml");
    }

    #[test]
    fn classifies_heads() {
        let atoms = b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n\
            0 1\n0 1\n0 1\nITEM: ATOMS id type x y z\n1 1 0 0 0\n";
        assert_eq!(classify(atoms), Content::AtomDump);
        let stress = String::from_utf8_lossy(atoms).replace("id type x y z", "id c_s[1]");
        assert!(matches!(
            classify(stress.as_bytes()),
            Content::AtomDumpWithoutPositions(_)
        ));
        let local = b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS pp pp pp\n";
        assert_eq!(classify(local), Content::LocalDump);
        assert_eq!(classify(b"units lj\natom_style granular\n"), Content::Other);
        assert_eq!(classify(b"\x1f\x8b\x08\0\0\0"), Content::Other);
    }

    #[test]
    fn globs() {
        assert!(glob_match("plough.*.txt", "plough.20500.txt"));
        assert!(glob_match("*", "x"));
        assert!(glob_match("d.?.gz", "d.5.gz"));
        assert!(!glob_match("d.?.gz", "d.50.gz"));
        assert!(!glob_match("plough.*.txt", "contacts.20500.txt"));
        assert!(glob_match("a*b*c", "axxbyybc"));
    }
}
