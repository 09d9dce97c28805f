//! CellScale (UStretch, BioTester, MicroSquisher) CSV exports: a few
//! parameter lines, then a header whose names carry the unit after an
//! underscore (`SetName, Cycle, Time_S, Size_mm, Displacement_mm,
//! Force_N`; MicroSquisher `Force_uN`, `Tip_um`), comma or tab separated.
//! The displacement column is `Displacement` (the grip travel), not `Size`.

use super::table::{self, Table};

/// Whether `text` looks like a CellScale export (its `Time_S` and `Force_`
/// headers, or a `SetName` column).
pub fn looks_like(text: &str) -> bool {
    text.lines().take(200).any(|l| {
        let lower = l.to_ascii_lowercase();
        (lower.contains("time_s") && lower.contains("force_")) || lower.contains("setname")
    })
}

/// Reads the export with the tolerant reader.
pub fn read(text: &str) -> Result<Table, String> {
    table::read_text(text, None, None)
}
