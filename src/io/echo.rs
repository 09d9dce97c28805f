//! The user's text as an error message quotes it: cut to a stated length
//! (a longer cell is cut, with its length said) and with control characters
//! (a lone carriage return, NUL) shown escaped, so a message is one readable
//! line whatever the file holds. The recording reader and the importer
//! quote cells, headers and units through it (a 100,000-character cell was
//! once echoed whole).

/// Most characters of one cell or value an error message quotes.
pub const ECHO_CHARS: usize = 60;
/// Most characters of a whole header line an error message quotes.
pub const ECHO_LINE_CHARS: usize = 200;

/// `text` as an error quotes a cell: at most [`ECHO_CHARS`] characters.
pub fn echo(text: &str) -> String {
    echo_within(text, ECHO_CHARS)
}

/// `text` as an error quotes it, at most `max` characters.
pub fn echo_within(text: &str, max: usize) -> String {
    let n = text.chars().count();
    let mut out: String = text.chars().take(max).flat_map(|c| c.escape_debug().collect::<Vec<_>>()).collect();
    if n > max {
        out.push_str(&format!("… ({n} characters)"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_text_is_cut_with_its_length_and_control_characters_escaped() {
        assert_eq!(echo("1.5"), "1.5");
        assert_eq!(echo("a\rb\0"), "a\\rb\\0");
        let long = "9".repeat(100_000);
        let e = echo(&long);
        assert!(e.starts_with(&"9".repeat(ECHO_CHARS)) && e.ends_with("… (100000 characters)"), "{e}");
        assert_eq!(echo_within("abcdef", 3), "abc… (6 characters)");
    }
}
