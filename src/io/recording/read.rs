//! Reading a recording: the preamble of `# key: value` lines, then the
//! header row and the data rows, each checked by [`super::validate`].

use super::validate::*;
use super::*;
use std::fs;
use std::path::Path;

impl Recording {
    /// Reads and validates the recording at `path`.
    pub fn read(path: &Path) -> Result<Recording, RecordingError> {
        let name = path.display().to_string();
        let bytes = fs::read(path).map_err(|error| RecordingError::Io { path: path.to_path_buf(), error })?;
        // A binary file is "not a recording", not an I/O failure.
        let text = String::from_utf8(bytes).map_err(|_| RecordingError::NotARecording {
            file: name.clone(),
            reason: "the file is not UTF-8 text".into(),
        })?;
        Recording::parse(&text, &name)
    }

    /// Parses and validates a recording held in `text`; `source_name` names
    /// it in error messages and warnings.
    pub fn parse(text: &str, source_name: &str) -> Result<Recording, RecordingError> {
        let file = source_name;
        // Spreadsheet exports often start with a byte-order mark.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let preamble = scan_preamble(text);
        check_is_recording(text, &preamble, file)?;
        let header = preamble.header.ok_or_else(|| RecordingError::NotARecording {
            file: file.to_string(),
            reason: "no header row after the metadata lines".into(),
        })?;
        let rig = read_rig(&preamble.metadata, file)?;
        let (probe_radius_mm, clamp_radius_mm) = match rig {
            Rig::Indentation => read_radii(&preamble.metadata, file)?,
            Rig::Compression { .. } | Rig::Bulk(_) => (0.0, 0.0),
        };
        let rate_mm_per_s = optional_number(&preamble.metadata, KEY_RATE, file)?;
        let sample = find_meta(&preamble.metadata, KEY_SAMPLE).map(|m| m.value.clone());
        let max_displacement = match rig {
            Rig::Indentation | Rig::Bulk(_) => None,
            Rig::Compression { capsule_radius_mm, prestretch } => Some(2.0 * capsule_radius_mm * prestretch),
        };
        let mut columns = read_columns(&text[header.offset..], header.line, file, max_displacement)?;
        if matches!(rig, Rig::Compression { .. } | Rig::Bulk(_)) {
            for key in [KEY_PROBE, KEY_CLAMP] {
                if let Some(m) = find_meta(&preamble.metadata, key) {
                    columns.warnings.push(format!(
                        "{file}:{}: key `{}` ignored: a {} recording has no probe or clamp",
                        m.line,
                        m.key,
                        if matches!(rig, Rig::Bulk(_)) { "bulk" } else { "compression" }
                    ));
                }
            }
        }
        Ok(Recording {
            metadata: preamble.metadata.into_iter().map(|m| (m.key, m.value)).collect(),
            probe_radius_mm,
            clamp_radius_mm,
            sample,
            rate_mm_per_s,
            time_s: columns.time,
            displacement_mm: columns.displacement,
            force_n: columns.force,
            cycle: columns.cycle,
            rig,
            warnings: columns.warnings,
        })
    }
}

/// A `# key: value` line, with its line number for error messages.
pub(super) struct MetaLine {
    pub(super) key: String,
    pub(super) value: String,
    pub(super) line: usize,
}

/// Where the header row starts in the text.
pub(super) struct HeaderPos {
    pub(super) offset: usize,
    pub(super) line: usize,
}

pub(super) struct Preamble {
    pub(super) metadata: Vec<MetaLine>,
    pub(super) header: Option<HeaderPos>,
}

/// Collects the metadata lines and finds the header row: the first line that
/// is neither blank nor a `#` line. `#` lines without a colon are comments.
pub(super) fn scan_preamble(text: &str) -> Preamble {
    let mut metadata = Vec::new();
    let mut offset = 0;
    for (index, raw) in text.split_inclusive('\n').enumerate() {
        let line = index + 1;
        let trimmed = raw.trim();
        if let Some(comment) = trimmed.strip_prefix('#') {
            // Split at the first colon only: values may contain colons.
            if let Some((key, value)) = comment.split_once(':') {
                metadata.push(MetaLine { key: key.trim().to_string(), value: value.trim().to_string(), line });
            }
        } else if !trimmed.is_empty() {
            return Preamble { metadata, header: Some(HeaderPos { offset, line }) };
        }
        offset += raw.len();
    }
    Preamble { metadata, header: None }
}

pub(super) fn find_meta<'a>(metadata: &'a [MetaLine], key: &str) -> Option<&'a MetaLine> {
    metadata.iter().find(|m| same_key(&m.key, key))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Column {
    Time,
    Displacement,
    Force,
    Cycle,
}

impl Column {
    pub(super) fn canonical(self) -> &'static str {
        match self {
            Column::Time => "time_s",
            Column::Displacement => "displacement_mm",
            Column::Force => "force_N",
            Column::Cycle => "cycle",
        }
    }

    /// Recognises a header cell. Case and all whitespace are ignored, so
    /// `Load (N)`, `load(n)` and ` FORCE_N ` all match; the aliases are the
    /// headers test machines commonly export.
    pub(super) fn from_header(name: &str) -> Option<Column> {
        let normalised: String = name.chars().filter(|c| !c.is_whitespace()).flat_map(char::to_lowercase).collect();
        match normalised.as_str() {
            "time_s" | "time(s)" => Some(Column::Time),
            "displacement_mm" | "displacement(mm)" | "extension(mm)" => Some(Column::Displacement),
            "force_n" | "force(n)" | "load(n)" => Some(Column::Force),
            "cycle" => Some(Column::Cycle),
            _ => None,
        }
    }
}

/// What each header cell means, with the header text kept for messages.
pub(super) struct Layout {
    pub(super) roles: Vec<Option<Column>>,
    pub(super) names: Vec<String>,
    pub(super) line: usize,
}

impl Layout {
    /// The header text as written, for naming the column in messages.
    pub(super) fn name_of(&self, column: Column) -> String {
        self.roles
            .iter()
            .position(|&role| role == Some(column))
            .map_or_else(|| column.canonical().to_string(), |i| self.names[i].clone())
    }
}

/// The data columns as read.
#[derive(Default)]
pub(super) struct Columns {
    pub(super) time: Option<Vec<f64>>,
    pub(super) displacement: Vec<f64>,
    pub(super) force: Vec<f64>,
    pub(super) cycle: Option<Vec<u32>>,
    pub(super) warnings: Vec<String>,
}

/// Reads the header row and the data rows. `data` starts at the header row,
/// which is line `header_line` of the file.
/// `max_displacement`: displacements must stay below it (a compression
/// recording's capsule diameter).
pub(super) fn read_columns(
    data: &str,
    header_line: usize,
    file: &str,
    max_displacement: Option<f64>,
) -> Result<Columns, RecordingError> {
    // Flexible so that we report wrong cell counts ourselves, with the line;
    // `#` lines among the rows are comments, as in the preamble.
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(data.as_bytes());
    let lines = LineIndex::new(data, header_line);
    let mut records = reader.records();
    let header = match records.next() {
        Some(record) => record.map_err(|e| csv_error(e, &lines, file))?,
        None => return Err(RecordingError::NotARecording { file: file.to_string(), reason: "no header row".into() }),
    };
    let layout = read_layout(&header, header_line, file)?;
    let mut columns = Columns {
        time: layout.roles.contains(&Some(Column::Time)).then(Vec::new),
        cycle: layout.roles.contains(&Some(Column::Cycle)).then(Vec::new),
        warnings: unknown_column_warnings(&layout, file),
        ..Columns::default()
    };
    for record in records {
        let record = record.map_err(|e| csv_error(e, &lines, file))?;
        let line = lines.line_of(record.position());
        // A whitespace-only line reads as one empty cell: a blank line.
        if record.len() == 1 && record[0].is_empty() {
            continue;
        }
        read_row(&record, line, &layout, file, &mut columns)?;
        if let (Some(max), Some(&d)) = (max_displacement, columns.displacement.last()) {
            if d >= max {
                return Err(RecordingError::ApproachBeyondDiameter {
                    file: file.to_string(),
                    line,
                    column: layout.name_of(Column::Displacement),
                    value: d,
                    diameter: max,
                });
            }
        }
    }
    if columns.displacement.len() < MIN_ROWS {
        return Err(RecordingError::TooFewRows { file: file.to_string(), rows: columns.displacement.len() });
    }
    Ok(columns)
}

/// Maps each header cell to its column and checks the required ones exist.
pub(super) fn read_layout(header: &csv::StringRecord, line: usize, file: &str) -> Result<Layout, RecordingError> {
    let names: Vec<String> = header.iter().map(str::to_string).collect();
    let roles: Vec<Option<Column>> = names.iter().map(|n| Column::from_header(n)).collect();
    // Two cells meaning the same column would make the data ambiguous.
    for (i, role) in roles.iter().enumerate() {
        if let Some(j) = role.and_then(|r| roles[..i].iter().position(|&o| o == Some(r))) {
            return Err(RecordingError::DuplicateColumn {
                file: file.to_string(),
                line,
                column: roles[i].map_or("", Column::canonical).to_string(),
                first: names[j].clone(),
                second: names[i].clone(),
            });
        }
    }
    for required in [Column::Displacement, Column::Force] {
        if !roles.contains(&Some(required)) {
            return Err(RecordingError::MissingColumn {
                file: file.to_string(),
                line,
                column: required.canonical().to_string(),
                header: super::validate::echo(&names.join(",")),
            });
        }
    }
    Ok(Layout { roles, names, line })
}

pub(super) fn unknown_column_warnings(layout: &Layout, file: &str) -> Vec<String> {
    layout
        .roles
        .iter()
        .zip(&layout.names)
        .filter(|(role, _)| role.is_none())
        .map(|(_, name)| format!("{file}:{}: unknown column `{}` ignored", layout.line, super::validate::echo(name)))
        .collect()
}

/// Parses one data row into `columns`, checking cell count, numbers,
/// cycles and that time does not go backwards.
pub(super) fn read_row(
    record: &csv::StringRecord,
    line: usize,
    layout: &Layout,
    file: &str,
    columns: &mut Columns,
) -> Result<(), RecordingError> {
    if record.len() != layout.roles.len() {
        return Err(RecordingError::BadRow {
            file: file.to_string(),
            line,
            expected: layout.roles.len(),
            found: record.len(),
        });
    }
    for ((cell, role), name) in record.iter().zip(&layout.roles).zip(&layout.names) {
        let Some(role) = role else { continue };
        match role {
            Column::Cycle => push_cycle(columns, parse_cycle(cell, file, line, name)?),
            Column::Time => {
                let time = parse_finite(cell, file, line, &column_field(name))?;
                check_time_order(columns, time, file, line, layout)?;
                columns.time.get_or_insert_with(Vec::new).push(time);
            }
            Column::Displacement => columns.displacement.push(parse_finite(cell, file, line, &column_field(name))?),
            Column::Force => columns.force.push(parse_finite(cell, file, line, &column_field(name))?),
        }
    }
    Ok(())
}

pub(super) fn push_cycle(columns: &mut Columns, cycle: u32) {
    columns.cycle.get_or_insert_with(Vec::new).push(cycle);
}

/// Maps byte offsets in the data part to line numbers of the original file.
/// We count lines ourselves: the csv reader's own line numbers drift on
/// blank lines and CRLF endings, but its byte offsets are reliable.
pub(super) struct LineIndex<'a> {
    pub(super) data: &'a str,
    pub(super) newlines: Vec<usize>,
    pub(super) header_line: usize,
}

impl<'a> LineIndex<'a> {
    pub(super) fn new(data: &'a str, header_line: usize) -> LineIndex<'a> {
        let newlines = data.match_indices('\n').map(|(i, _)| i).collect();
        LineIndex { data, newlines, header_line }
    }

    /// The file line on which the record at `position` starts. The csv
    /// reader may place a record's offset before the blank lines or the
    /// `\n` of a CRLF that precede it, so skip whitespace to its first cell.
    pub(super) fn line_of(&self, position: Option<&csv::Position>) -> usize {
        let byte = position.and_then(|p| usize::try_from(p.byte()).ok()).unwrap_or(0);
        let start = self
            .data
            .get(byte..)
            .and_then(|rest| rest.find(|c: char| !c.is_whitespace()))
            .map_or(byte, |skip| byte + skip);
        let line_within = self.newlines.partition_point(|&nl| nl < start);
        self.header_line.saturating_add(line_within)
    }
}

pub(super) fn csv_error(error: csv::Error, lines: &LineIndex, file: &str) -> RecordingError {
    RecordingError::Malformed {
        file: file.to_string(),
        line: lines.line_of(error.position()),
        message: error.to_string(),
    }
}
