//! The injection check: every string a deck writes (file names, scene strings) must be one
//! plain word for the engine's input parser.
//!
//! A LIGGGHTS/LAMMPS deck is code: `shell` runs programs, `$` and `v_` expand variables, `&`
//! continues a line, `#` starts a comment, quotes group words, `*` and `%` change what a file name
//! means, a newline or `;`-free whitespace starts another word or command. So a string is
//! accepted only when it is non-empty, at most 200 characters, and made of ASCII letters,
//! digits and `_ - . + /`, not starting with `-` (an option to the engine). Everything else is
//! refused with an error naming the key.

use super::DeckError;

/// Characters a deck word may hold besides ASCII letters and digits.
const ALLOWED_PUNCTUATION: &[char] = &['_', '-', '.', '+', '/'];

/// Longest word accepted.
const MAX_LEN: usize = 200;

/// Checks that `value` (from `key`) is one harmless word; returns it.
pub fn plain_word<'a>(key: &str, value: &'a str) -> Result<&'a str, DeckError> {
    let refuse = |reason: String| DeckError::UnsafeString {
        key: key.to_string(),
        value: value.escape_debug().to_string(),
        reason,
    };
    if value.is_empty() {
        return Err(refuse("is empty".into()));
    }
    if value.len() > MAX_LEN {
        return Err(refuse(format!("is longer than {MAX_LEN} characters")));
    }
    if let Some(c) = value
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || ALLOWED_PUNCTUATION.contains(c)))
    {
        return Err(refuse(format!(
            "holds {:?}, which could start or change an engine command (allowed: letters, digits, _ - . + /)",
            c
        )));
    }
    if value.starts_with('-') {
        return Err(refuse("starts with '-'".into()));
    }
    Ok(value)
}

/// Checks every string value of a TOML tree, naming each by its dotted key.
pub fn check_tree(prefix: &str, value: &toml::Value) -> Result<(), DeckError> {
    match value {
        toml::Value::String(s) => plain_word(prefix, s).map(|_| ()),
        toml::Value::Array(items) => items
            .iter()
            .enumerate()
            .try_for_each(|(i, v)| check_tree(&format!("{prefix}[{i}]"), v)),
        toml::Value::Table(table) => table.iter().try_for_each(|(k, v)| {
            plain_word(&join(prefix, "(key)"), k)?;
            check_tree(&join(prefix, k), v)
        }),
        _ => Ok(()),
    }
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused_key(key: &str, value: &str) -> String {
        match plain_word(key, value) {
            Err(DeckError::UnsafeString { key, .. }) => key,
            other => panic!("{value:?} was not refused: {other:?}"),
        }
    }

    #[test]
    fn a_newline_followed_by_shell_is_refused_naming_the_key() {
        assert_eq!(refused_key("name", "plough\nshell rm -rf /"), "name");
        let e = plain_word("name", "plough\nshell rm -rf /").unwrap_err();
        let text = e.to_string();
        assert!(text.contains("`name`") && text.contains("\\n"), "{text}");
    }

    #[test]
    fn every_command_character_is_refused() {
        for bad in [
            "a&b", "a$b", "a\"b", "a'b", "a#b", "a b", "a\tb", "a\rb", "a;b", "a*b", "a%b", "${x}",
            "a`b", "a|b", "a>b", "", "-in", "ä",
        ] {
            refused_key("k", bad);
        }
        assert!(plain_word("k", &"a".repeat(201)).is_err());
    }

    #[test]
    fn plain_names_and_paths_pass() {
        for good in ["plough", "run_1.b", "out/dumps", "v+2", "a-b", "/abs/path"] {
            assert_eq!(plain_word("k", good).unwrap(), good);
        }
    }

    #[test]
    fn tree_check_names_the_dotted_key() {
        let tree: toml::Value =
            toml::from_str("units = \"lj\"\n[plough]\nlabel = \"x\\nshell rm -rf /\"\n").unwrap();
        match check_tree("", &tree) {
            Err(DeckError::UnsafeString { key, .. }) => assert_eq!(key, "plough.label"),
            other => panic!("not refused: {other:?}"),
        }
        let arr: toml::Value = toml::from_str("names = [\"ok\", \"a#b\"]").unwrap();
        match check_tree("", &arr) {
            Err(DeckError::UnsafeString { key, .. }) => assert_eq!(key, "names[1]"),
            other => panic!("not refused: {other:?}"),
        }
    }
}
