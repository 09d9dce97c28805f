//! Instron Bluehill CSV (“Raw data” export): a preamble of
//! `Name,"value",unit` lines (and, in Bluehill Universal, an optional
//! results table), a header row (`Time,Extension,Load` or longer), a units
//! row in parentheses (`(s),(mm),(N)`), every value quoted, thousands
//! separators inside the quotes (`"1,000.06200"`), CRLF line ends;
//! compression is exported as negative extension and load (the sign stage
//! handles that). The tolerant reader does the work; this file says what
//! makes a file Bluehill.

use super::table::{self, Table};

/// Whether `text` looks like a Bluehill export: a header with Instron's
/// names followed by a parenthesised units row.
pub fn looks_like(text: &str) -> bool {
    let lines = table::lines(text);
    lines.windows(2).take(200).any(|w| {
        let header = w[0].1.to_ascii_lowercase();
        let units = w[1].1.trim();
        (header.contains("extension") || header.contains("load"))
            && units.starts_with(['(', '"'])
            && units.contains("(")
            && units.contains(')')
    })
}

/// Reads a Bluehill CSV.
pub fn read(text: &str) -> Result<Table, String> {
    table::read_text(text, Some(','), None)
}
