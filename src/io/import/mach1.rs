//! Biomomentum Mach-1 Motion text files: tagged blocks (`<INFO>` …
//! `<END INFO>` with `key<TAB>value` lines, one function block such as
//! `<Move Relative>` per step, and `<DATA>` … `<END DATA>` holding a
//! tab-separated table whose headers carry the unit after a comma,
//! `Time, s`, `Position (z), mm`, `Fz, gf`). Several `<DATA>` blocks (one
//! per function of a sequence) are joined in file order.

use super::table::{self, Table};
use crate::io::echo::{echo_within, ECHO_LINE_CHARS};

/// Whether `text` is a Mach-1 file (it has a `<DATA>` tag).
pub fn looks_like(text: &str) -> bool {
    text.lines().take(5_000).any(|l| l.trim().eq_ignore_ascii_case("<DATA>"))
}

/// Reads the `<INFO>` pairs and the `<DATA>` tables. The header of every
/// block after the first must equal the first's.
pub fn read(text: &str) -> Result<Table, String> {
    let lines = table::lines(text);
    let mut meta = Vec::new();
    let mut section: Option<String> = None;
    let mut rows: Vec<(usize, Vec<String>)> = Vec::new();
    let mut blocks = 0usize;
    let mut header: Option<(usize, Vec<String>)> = None;
    let mut in_data = false;
    let mut expect_header = false;
    for &(n, line) in &lines {
        let t = line.trim();
        if t.starts_with('<') && t.ends_with('>') {
            let tag = t[1..t.len() - 1].trim().to_string();
            let upper = tag.to_ascii_uppercase();
            if upper == "DATA" {
                in_data = true;
                expect_header = true;
                blocks += 1;
            } else if upper.starts_with("END") {
                in_data = false;
            } else if upper != "INFO" {
                section = Some(tag);
            }
            continue;
        }
        if in_data {
            let cells = table::split_cells(line, '\t');
            if cells.is_empty() {
                continue;
            }
            if expect_header {
                expect_header = false;
                match &header {
                    None => header = Some((n, cells)),
                    Some((first, h)) if *h != cells => {
                        return Err(format!(
                            "line {n}: the header of <DATA> block {blocks} differs from the first (line {first}): `{}` vs `{}`",
                            echo_within(&cells.join("\t"), ECHO_LINE_CHARS),
                            echo_within(&h.join("\t"), ECHO_LINE_CHARS)
                        ))
                    }
                    Some(_) => {}
                }
                continue;
            }
            rows.push((n, cells));
        } else if let Some((k, v)) = t.split_once('\t').or_else(|| t.split_once(':')) {
            let key = match &section {
                Some(s) => format!("{s}: {}", k.trim().trim_end_matches(':')),
                None => k.trim().trim_end_matches(':').to_string(),
            };
            if !v.trim().is_empty() {
                meta.push((key, v.trim().to_string()));
            }
        }
    }
    let (header_line, header) = header.ok_or("no header row in a <DATA> block")?;
    let mut all = vec![(header_line, header)];
    all.extend(rows);
    let mut t = table::build(all, Some('\t'), None, None)?;
    t.meta = meta;
    t.repeated_headers = blocks.saturating_sub(1);
    Ok(t)
}
