//! The tolerant tabular reader every text export goes through: decoding
//! (UTF-8 with or without BOM, UTF-16 with BOM, else Latin-1), line ends
//! (CRLF, CR, LF), the delimiter (tab, `;`, `,`), quoted cells, numbers
//! with decimal commas or thousands separators, blank trailing cells and
//! trailing tabs, a units row under the header, and header blocks repeated
//! in the data. It finds the header and the rows; it knows no vendor.

use super::units::looks_like_unit;

/// How numbers are written in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decimal {
    /// `1234.5`, `1,234.5` (comma or space groups thousands).
    Point,
    /// `1234,5`, `1.234,5` (dot or space groups thousands).
    Comma,
}

impl Decimal {
    pub fn id(self) -> &'static str {
        match self {
            Decimal::Point => "point",
            Decimal::Comma => "comma",
        }
    }
}

/// One data row: its 1-based line (or sheet row) and its cells as written.
#[derive(Debug, Clone)]
pub struct Row {
    pub line: usize,
    pub cells: Vec<String>,
}

/// A table found in an export: preamble key/values, header, units row,
/// data rows, and what the reader had to get past.
#[derive(Debug, Clone)]
pub struct Table {
    /// Preamble `key, value[, unit]` pairs in file order (vendor metadata).
    pub meta: Vec<(String, String)>,
    pub header: Vec<String>,
    pub header_line: usize,
    /// The units row under the header, one entry per column (if any).
    pub units: Option<Vec<String>>,
    pub rows: Vec<Row>,
    pub delimiter: Option<char>,
    pub decimal: Decimal,
    /// Header blocks found again inside the data (and skipped).
    pub repeated_headers: usize,
    /// Non-data lines inside the data that were skipped, `line: text`.
    pub skipped: Vec<String>,
    /// Where rows come from: `None` for a text file, the sheet for a workbook.
    pub sheet: Option<String>,
}

impl Table {
    /// `file:line` for a text file, `file [sheet `S`]:row` for a workbook.
    pub fn place(&self, file: &str, line: usize) -> String {
        match &self.sheet {
            None => format!("{file}:{line}"),
            Some(s) => format!("{file} [sheet `{s}`]:{line}"),
        }
    }
}

/// Bytes to text: UTF-8 (a BOM is dropped), UTF-16 with a BOM, and
/// otherwise Latin-1 (Windows exports with `µ` or `ü` in a legacy code page).
pub fn decode(bytes: &[u8]) -> (String, &'static str) {
    if let Some(rest) = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF]) {
        if let Ok(t) = std::str::from_utf8(rest) {
            return (t.to_string(), "UTF-8 with BOM");
        }
    }
    for (bom, little) in [([0xFF, 0xFE], true), ([0xFE, 0xFF], false)] {
        if let Some(rest) = bytes.strip_prefix(&bom) {
            let units: Vec<u16> = rest
                .chunks(2)
                .filter(|c| c.len() == 2)
                .map(|c| if little { u16::from_le_bytes([c[0], c[1]]) } else { u16::from_be_bytes([c[0], c[1]]) })
                .collect();
            return (String::from_utf16_lossy(&units), "UTF-16");
        }
    }
    match std::str::from_utf8(bytes) {
        Ok(t) => (t.to_string(), "UTF-8"),
        Err(_) => (bytes.iter().map(|&b| b as char).collect(), "Latin-1"),
    }
}

/// Lines with their 1-based numbers, split at CRLF, CR or LF.
pub fn lines(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start = 0;
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'\n' => {
                out.push(&text[start..i]);
                start = i + 1;
            }
            b'\r' => {
                out.push(&text[start..i]);
                if bytes.get(i + 1) == Some(&b'\n') {
                    i += 1;
                }
                start = i + 1;
            }
            _ => {}
        }
        i += 1;
    }
    if start < text.len() {
        out.push(&text[start..]);
    }
    out.into_iter().enumerate().map(|(n, l)| (n + 1, l)).collect()
}

/// Splits one line at `delimiter`, honouring double quotes (`""` inside a
/// quoted cell is a quote). Cells are trimmed; trailing empty cells (blank
/// trailing cells, trailing tabs) are dropped.
pub fn split_cells(line: &str, delimiter: char) -> Vec<String> {
    let mut cells = Vec::new();
    let mut cell = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        if quoted {
            if c == '"' {
                if chars.peek() == Some(&'"') {
                    cell.push('"');
                    chars.next();
                } else {
                    quoted = false;
                }
            } else {
                cell.push(c);
            }
        } else if c == '"' && cell.trim().is_empty() {
            cell.clear();
            quoted = true;
        } else if c == delimiter {
            cells.push(cell.trim().to_string());
            cell.clear();
        } else {
            cell.push(c);
        }
    }
    cells.push(cell.trim().to_string());
    while cells.last().is_some_and(|c| c.is_empty()) {
        cells.pop();
    }
    cells
}

/// Parses a number written with `decimal`; thousands separators are
/// accepted only in groups of three. `None` if the cell is not a number.
pub fn parse_number(cell: &str, decimal: Decimal) -> Option<f64> {
    let t = cell.trim().replace(['\u{a0}', '\u{202f}'], " ");
    if t.is_empty() {
        return None;
    }
    let (group, point) = match decimal {
        Decimal::Point => (',', '.'),
        Decimal::Comma => ('.', ','),
    };
    let (mantissa, exponent) = split_exponent(&t);
    let (sign, body) = match mantissa.strip_prefix(['-', '+', '−']) {
        Some(rest) => (if mantissa.starts_with('+') { "" } else { "-" }, rest.trim_start()),
        None => ("", mantissa),
    };
    let (int_part, frac_part) = match body.split_once(point) {
        Some((i, f)) => (i, Some(f)),
        None => (body, None),
    };
    let int_digits = ungroup(int_part, group)?;
    let mut text = format!("{sign}{int_digits}");
    if let Some(f) = frac_part {
        if !f.chars().all(|c| c.is_ascii_digit()) || (f.is_empty() && int_digits.is_empty()) {
            return None;
        }
        text.push('.');
        text.push_str(f);
    } else if int_digits.is_empty() {
        return None;
    }
    if let Some(e) = exponent {
        text.push('e');
        text.push_str(e);
    }
    text.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// `1.5E-03` → (`1.5`, `-03`).
fn split_exponent(t: &str) -> (&str, Option<&str>) {
    match t.find(['e', 'E']) {
        Some(i) if i > 0 => {
            let e = &t[i + 1..];
            let digits = e.strip_prefix(['-', '+']).unwrap_or(e);
            if !digits.is_empty() && digits.chars().all(|c| c.is_ascii_digit()) {
                (&t[..i], Some(e))
            } else {
                (t, None)
            }
        }
        _ => (t, None),
    }
}

/// The digits of an integer part, thousands separators (`group`, space,
/// apostrophe) removed when every group after the first has three digits.
fn ungroup(int_part: &str, group: char) -> Option<String> {
    if int_part.chars().all(|c| c.is_ascii_digit()) {
        return Some(int_part.to_string());
    }
    let groups: Vec<&str> = int_part.split([group, ' ', '\'']).collect();
    let first_ok = !groups[0].is_empty() && groups[0].len() <= 3;
    let ok = first_ok
        && groups.iter().all(|g| g.chars().all(|c| c.is_ascii_digit()))
        && groups[1..].iter().all(|g| g.len() == 3);
    ok.then(|| groups.concat())
}

/// Chooses the decimal mark from the cells: a comma followed by other
/// than three digits, or after a dot, means decimal commas; a dot after a
/// comma, or a cell with a dot and no comma, means decimal points. Cells
/// like `1,000` alone are decided by the delimiter (`,` → point).
pub fn sniff_decimal<'a>(cells: impl Iterator<Item = &'a str>, delimiter: Option<char>) -> Decimal {
    let (mut comma_votes, mut point_votes) = (0usize, 0usize);
    for cell in cells {
        let t = cell.trim();
        if !t.chars().next().is_some_and(|c| c.is_ascii_digit() || "-+−.,".contains(c)) {
            continue;
        }
        let (c, d) = (t.rfind(','), t.rfind('.'));
        match (c, d) {
            (Some(c), Some(d)) if d > c => point_votes += 1,
            (Some(_), Some(_)) => comma_votes += 1,
            (None, Some(_)) => point_votes += 1,
            (Some(c), None) => {
                let after = t[c + 1..].chars().take_while(|ch| ch.is_ascii_digit()).count();
                if after != 3 || t.matches(',').count() == 1 && t[..c].trim_start_matches(['-', '+']) == "0" {
                    comma_votes += 1;
                }
            }
            (None, None) => {}
        }
    }
    if comma_votes > point_votes || (comma_votes > 0 && point_votes == 0 && delimiter != Some(',')) {
        Decimal::Comma
    } else {
        Decimal::Point
    }
}

/// Picks the delimiter that splits the most lines into two or more
/// numeric-looking cells (ties: tab, then `;`, then `,`).
pub fn sniff_delimiter(lines: &[(usize, &str)]) -> char {
    let mut best = (',', 0usize);
    for delimiter in ['\t', ';', ','] {
        let score = lines
            .iter()
            .filter(|(_, l)| {
                let cells = split_cells(l, delimiter);
                cells.len() >= 2 && cells.iter().filter(|c| !c.is_empty()).all(|c| numeric_either(c))
            })
            .count();
        if score > best.1 {
            best = (delimiter, score);
        }
    }
    best.0
}

/// A number in either decimal style.
fn numeric_either(cell: &str) -> bool {
    parse_number(cell, Decimal::Point).is_some() || parse_number(cell, Decimal::Comma).is_some()
}

/// A data row: at least two cells and at least half of the non-empty ones numbers.
fn is_data(cells: &[String], decimal: Decimal) -> bool {
    let filled: Vec<&String> = cells.iter().filter(|c| !c.is_empty()).collect();
    let numbers = filled.iter().filter(|c| parse_number(c, decimal).is_some()).count();
    filled.len() >= 2 && numbers * 2 >= filled.len() && numbers >= 2
}

fn same_row(a: &[String], b: &[String]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.trim().eq_ignore_ascii_case(y.trim()))
}

/// Builds a table from rows of cells (text lines already split, or sheet
/// rows): the header is the last non-data row before the first data row,
/// with a units row between them when the row right above the data looks
/// like units; rows above the header are preamble metadata.
pub fn build(
    rows: Vec<(usize, Vec<String>)>,
    delimiter: Option<char>,
    decimal: Option<Decimal>,
    sheet: Option<String>,
) -> Result<Table, String> {
    let decimal = decimal.unwrap_or_else(|| {
        sniff_decimal(rows.iter().flat_map(|(_, cells)| cells.iter().map(String::as_str)), delimiter)
    });
    let data: Vec<bool> = rows.iter().map(|(_, cells)| is_data(cells, decimal)).collect();
    let blank = |i: usize| rows[i].1.iter().all(|c| c.is_empty());
    // The data table is the longest run of data rows (a Bluehill results
    // table above the raw data is a short run); blank lines do not break a run.
    let (mut best, mut run_start, mut run_len) = ((0usize, 0usize), None, 0usize);
    for (i, &is_data_row) in data.iter().enumerate() {
        if is_data_row {
            let start = *run_start.get_or_insert(i);
            run_len += 1;
            if run_len > best.1 {
                best = (start, run_len);
            }
        } else if !blank(i) {
            run_start = None;
            run_len = 0;
        }
    }
    if best.1 == 0 {
        return Err("no data rows: no line has two or more numeric cells".to_string());
    }
    let first_data = best.0;
    let candidates: Vec<usize> = (0..first_data).filter(|&i| !blank(i)).collect();
    let (header_index, units) = match candidates.as_slice() {
        [.., h, u]
            if rows[*h].1.len() >= 2
                && rows[*u].1.iter().any(|c| !c.is_empty())
                && rows[*u].1.iter().all(|c| looks_like_unit(c)) =>
        {
            (*h, Some(rows[*u].1.clone()))
        }
        [.., h] => (*h, None),
        [] => return Err("no header row above the data (first data row is the first line)".into()),
    };
    // Repeated header blocks: the data start under the header's first appearance.
    let first_header =
        (0..=header_index).find(|&i| same_row(&rows[i].1, &rows[header_index].1)).unwrap_or(header_index);
    let first_data = (first_header + 1..rows.len()).find(|&i| data[i]).unwrap_or(first_data);
    let header = rows[header_index].1.clone();
    if header.len() < 2 {
        return Err(format!("line {}: the header row has fewer than two columns", rows[header_index].0));
    }
    let meta = preamble_meta(&rows[..first_header], &data[..first_header]);
    let mut table = Table {
        meta,
        header_line: rows[header_index].0,
        header,
        units,
        rows: Vec::new(),
        delimiter,
        decimal,
        repeated_headers: 0,
        skipped: Vec::new(),
        sheet,
    };
    for (line, cells) in rows.into_iter().skip(first_data) {
        if cells.iter().all(|c| c.is_empty()) {
            continue;
        }
        if is_data(&cells, decimal)
            || (cells.len() == table.header.len() && cells.iter().any(|c| parse_number(c, decimal).is_some()))
        {
            table.rows.push(Row { line, cells });
        } else if same_row(&cells, &table.header) {
            table.repeated_headers += 1;
        } else if table.units.as_ref().is_some_and(|u| same_row(&cells, u)) {
        } else {
            table.skipped.push(format!("{line}: {}", cells.join(" | ")));
        }
    }
    Ok(table)
}

/// The preamble's key/value pairs; a short data table in it (Bluehill's
/// results table) gives `header: value` pairs from the row above.
fn preamble_meta(rows: &[(usize, Vec<String>)], data: &[bool]) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut last_text: Option<&Vec<String>> = None;
    for ((_, cells), &is_data) in rows.iter().zip(data) {
        match (is_data, last_text) {
            (true, Some(head)) if head.len() >= cells.len() => {
                for (k, v) in head.iter().zip(cells) {
                    if !k.is_empty() && !v.is_empty() {
                        out.push((format!("result: {k}"), v.clone()));
                    }
                }
            }
            _ => {
                if !is_data && cells.len() >= 2 && !cells.iter().all(|c| looks_like_unit(c)) {
                    last_text = Some(cells);
                }
                out.extend(meta_pair(cells));
            }
        }
    }
    out
}

/// A preamble row as `key, value`: `Name,"value",unit` → (`Name`, `value unit`);
/// `key: value` in one cell is split at the colon.
fn meta_pair(cells: &[String]) -> Option<(String, String)> {
    let filled: Vec<&str> = cells.iter().map(|c| c.trim()).filter(|c| !c.is_empty()).collect();
    match filled.as_slice() {
        [] => None,
        [one] => {
            let (k, v) = one.split_once(':').or_else(|| one.split_once('='))?;
            let k = k.trim().trim_start_matches('<').trim();
            (!k.is_empty() && !v.trim().is_empty()).then(|| (k.to_string(), v.trim().to_string()))
        }
        [key, rest @ ..] => Some((key.trim_end_matches(':').trim().to_string(), rest.join(" "))),
    }
}

/// Reads a delimited text export into a table. `delimiter`: `None` to sniff.
pub fn read_text(text: &str, delimiter: Option<char>, decimal: Option<Decimal>) -> Result<Table, String> {
    let lines = lines(text);
    let delimiter = delimiter.unwrap_or_else(|| sniff_delimiter(&lines));
    let rows = lines.iter().map(|&(n, l)| (n, split_cells(l, delimiter))).collect();
    build(rows, Some(delimiter), decimal, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_both_decimal_styles_with_thousands_separators() {
        let p = Decimal::Point;
        let c = Decimal::Comma;
        assert_eq!(parse_number("1,000.06200", p), Some(1000.062));
        assert_eq!(parse_number("-1,234,567.5", p), Some(-1234567.5));
        assert_eq!(parse_number("12,5", c), Some(12.5));
        assert_eq!(parse_number("1.234,5", c), Some(1234.5));
        assert_eq!(parse_number("1 234,5", c), Some(1234.5));
        assert_eq!(parse_number("1,5E-03", c), Some(1.5e-3));
        assert_eq!(parse_number("-.5", p), Some(-0.5));
        assert_eq!(parse_number("1,00.5", p), None, "a group of two digits is not a thousands group");
        assert_eq!(parse_number("abc", p), None);
        assert_eq!(parse_number("nan", p), None);
        assert_eq!(parse_number("", p), None);
    }

    #[test]
    fn line_ends_crlf_cr_and_lf_all_split() {
        let l = lines("a\r\nb\rc\nd");
        assert_eq!(l.iter().map(|x| x.1).collect::<Vec<_>>(), ["a", "b", "c", "d"]);
        assert_eq!(l[3].0, 4);
    }

    #[test]
    fn quoted_cells_and_trailing_tabs() {
        assert_eq!(split_cells(r#""1,000.5","x ""y""",3"#, ','), ["1,000.5", "x \"y\"", "3"]);
        assert_eq!(split_cells("1\t2\t\t\t", '\t'), ["1", "2"]);
    }

    #[test]
    fn the_delimiter_and_decimal_are_sniffed() {
        let text = "Zeit;Kraft\n0,0;0,125\n0,1;0,250\n";
        let l = lines(text);
        assert_eq!(sniff_delimiter(&l), ';');
        let t = read_text(text, None, None).unwrap();
        assert_eq!(t.decimal, Decimal::Comma);
        let text = "\"Time\",\"Load\"\n\"1,000.5\",\"2.0\"\n\"1,001.5\",\"3.0\"\n";
        let t = read_text(text, None, None).unwrap();
        assert_eq!((t.delimiter, t.decimal), (Some(','), Decimal::Point));
        assert_eq!(parse_number(&t.rows[0].cells[0], t.decimal), Some(1000.5));
    }

    #[test]
    fn header_units_row_and_repeated_headers() {
        let text = "Sample,\"S1\"\nTime,Load\n(s),(N)\n0,1\n1,2\nTime,Load\n(s),(N)\n2,3\n";
        let t = read_text(text, None, None).unwrap();
        assert_eq!(t.header, ["Time", "Load"]);
        assert_eq!(t.units.as_deref(), Some(&["(s)".to_string(), "(N)".to_string()][..]));
        assert_eq!(t.rows.len(), 3);
        assert_eq!(t.repeated_headers, 1);
        assert_eq!(t.meta, [("Sample".to_string(), "S1".to_string())]);
        assert_eq!(t.rows[2].line, 8);
    }
}
