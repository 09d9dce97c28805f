//! Any other CSV/TSV/TXT: the tolerant reader finds delimiter, decimal
//! mark, header and units; the columns come from the header or from
//! `--time-column --displacement-column --force-column`, the units from the
//! header or `--units s,mm,N`.

use super::table::{self, Table};

/// Reads a generic delimited file.
pub fn read(text: &str) -> Result<Table, String> {
    table::read_text(text, None, None)
}
