//! Zwick/Roell testXpert exports: `.xlsx` workbooks with one sheet per
//! specimen (a header row of localised names such as `Prüfzeit`,
//! `Standardkraft`, `Dehnung` or `Temps d'essai`, `Force standard`,
//! `Allongement`, usually a units row, then numbers), read with
//! `calamine`; and the CSV/TXT export with `;` between cells, decimal
//! commas and a preamble of specimen parameters. `--sheet NAME|N|all`
//! chooses sheets.

use super::table::{self, Table};
use std::io::Cursor;

/// `--sheet`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SheetChoice {
    Name(String),
    /// 1-based.
    Index(usize),
    All,
}

impl SheetChoice {
    pub fn parse(text: &str) -> SheetChoice {
        let t = text.trim();
        if t.eq_ignore_ascii_case("all") {
            SheetChoice::All
        } else if let Ok(n) = t.parse::<usize>() {
            SheetChoice::Index(n)
        } else {
            SheetChoice::Name(t.to_string())
        }
    }
}

/// German/French/English header words that mark a testXpert table.
pub fn looks_like(text: &str) -> bool {
    let lower = text.chars().take(20_000).collect::<String>().to_lowercase();
    ["standardkraft", "prüfzeit", "pruefzeit", "force standard", "temps d'essai", "standard force", "traversenweg"]
        .iter()
        .any(|w| lower.contains(w))
}

/// Reads the CSV/TXT export (`;`, decimal commas; the reader sniffs both).
pub fn read_text(text: &str) -> Result<Table, String> {
    table::read_text(text, None, None)
}

/// The sheets of a workbook that hold a data table, chosen by `choice`
/// (`None`: the only sheet with data, else an error listing them).
pub fn read_xlsx(bytes: &[u8], choice: Option<&SheetChoice>) -> Result<Vec<Table>, String> {
    use calamine::Reader;
    let mut book = calamine::open_workbook_auto_from_rs(Cursor::new(bytes.to_vec()))
        .map_err(|e| format!("not a readable workbook: {e}"))?;
    let names = book.sheet_names();
    let wanted: Vec<String> = match choice {
        Some(SheetChoice::Name(n)) => match names.iter().find(|s| s.trim().eq_ignore_ascii_case(n.trim())) {
            Some(s) => vec![s.clone()],
            None => return Err(format!("--sheet `{n}`: no such sheet (sheets: {})", names.join(", "))),
        },
        Some(SheetChoice::Index(i)) => match names.get(i.wrapping_sub(1)) {
            Some(s) => vec![s.clone()],
            None => return Err(format!("--sheet {i}: the workbook has {} sheets (1-based)", names.len())),
        },
        Some(SheetChoice::All) | None => names.clone(),
    };
    let mut tables = Vec::new();
    let mut reasons = Vec::new();
    for name in &wanted {
        let range = book.worksheet_range(name).map_err(|e| format!("sheet `{name}`: {e}"))?;
        let first_row = range.start().map_or(0, |(r, _)| r as usize);
        let first_col = range.start().map_or(0, |(_, c)| c as usize);
        let rows: Vec<(usize, Vec<String>)> = range
            .rows()
            .enumerate()
            .map(|(i, row)| {
                let mut cells: Vec<String> = std::iter::repeat_n(String::new(), first_col).collect();
                cells.extend(row.iter().map(cell_text));
                while cells.last().is_some_and(|c| c.is_empty()) {
                    cells.pop();
                }
                (first_row + i + 1, cells)
            })
            .collect();
        match table::build(rows, None, Some(table::Decimal::Point), Some(name.clone())) {
            Ok(t) => tables.push(t),
            Err(e) => reasons.push(format!("sheet `{name}`: {e}")),
        }
    }
    if tables.is_empty() {
        return Err(format!("no sheet holds a data table ({})", reasons.join("; ")));
    }
    if choice.is_none() && tables.len() > 1 {
        let with_data: Vec<String> = tables.iter().filter_map(|t| t.sheet.clone()).collect();
        return Err(format!(
            "the workbook has {} sheets with data ({}); choose with --sheet NAME|N|all",
            with_data.len(),
            with_data.join(", ")
        ));
    }
    Ok(tables)
}

/// A cell as text: numbers in shortest round-trip form (so nothing is
/// lost), text trimmed, empty and error cells empty.
fn cell_text(cell: &calamine::Data) -> String {
    use calamine::Data;
    match cell {
        Data::Int(i) => i.to_string(),
        Data::Float(f) => format!("{f:e}"),
        Data::String(s) => s.trim().to_string(),
        Data::Bool(b) => b.to_string(),
        Data::DateTime(d) => d.as_f64().to_string(),
        Data::DateTimeIso(s) | Data::DurationIso(s) => s.clone(),
        Data::Error(_) | Data::Empty => String::new(),
    }
}
