//! Which export column is time, which displacement and which force, and
//! in what unit: by `--time-column/--displacement-column/--force-column`
//! (a header name or a 1-based index) or else by the headers testing
//! machines write, in English, French and German; then each chosen column
//! read as numbers in the recording's units, every bad cell named by file,
//! line and column.

use super::table::{parse_number, Table};
use super::units::{known_units, parse_unit, split_header, strip_brackets, Quantity, Unit};
use super::ImportError;
use crate::io::echo::{echo, echo_within, ECHO_LINE_CHARS};

/// A column named on the command line: a header name or a 1-based index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ColumnRef {
    Name(String),
    Index(usize),
}

impl ColumnRef {
    /// `3` is an index, anything else a header name.
    pub fn parse(text: &str) -> ColumnRef {
        match text.trim().parse::<usize>() {
            Ok(i) => ColumnRef::Index(i),
            Err(_) => ColumnRef::Name(text.trim().to_string()),
        }
    }
}

/// Headers that name each quantity, best first (normalised: lower case,
/// accents and units removed). The first list entry found wins; position
/// and force prefer the z axis of multi-axis rigs (Mach-1).
const TIME: &[&str] = &[
    "time",
    "time_s",
    "test time",
    "elapsed time",
    "total time",
    "temps",
    "temps d'essai",
    "temps essai",
    "pruefzeit",
    "prufzeit",
    "testzeit",
    "zeit",
    "versuchszeit",
    "t",
];
const DISPLACEMENT: &[&str] = &[
    "displacement",
    "displacement_mm",
    "extension",
    "compressive extension",
    "tensile extension",
    "deplacement",
    "position (z)",
    "position z",
    "z position",
    "position",
    "indentation",
    "depth",
    "deformation",
    "verformung",
    "standardweg",
    "traversenweg",
    "traverse",
    "weg",
    "allongement",
    "crosshead",
    "tip",
    "dehnung",
    "strain",
];
const FORCE: &[&str] = &[
    "force",
    "force_n",
    "load",
    "compressive load",
    "tensile load",
    "standard force",
    "force standard",
    "standardkraft",
    "kraft",
    "charge",
    "fz",
    "force (z)",
    "force z",
    "f",
];

/// Lower case, accents folded (`ü` → `u`, `é` → `e`, `ß` → `ss`),
/// spaces collapsed, a `Prüf`/`Pruef` spelling made one.
pub fn normalise(name: &str) -> String {
    let mut out = String::new();
    for c in name.trim().chars().flat_map(char::to_lowercase) {
        match c {
            'ä' | 'à' | 'â' | 'á' => out.push('a'),
            'é' | 'è' | 'ê' | 'ë' => out.push('e'),
            'ö' | 'ô' | 'ó' => out.push('o'),
            'ü' | 'û' | 'ù' | 'ú' => out.push('u'),
            'î' | 'ï' | 'í' => out.push('i'),
            'ç' => out.push('c'),
            'ß' => out.push_str("ss"),
            '’' | '`' => out.push('\''),
            c => out.push(c),
        }
    }
    let out = out.replace("pruef", "pruf").replace("prüf", "pruf");
    out.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// One chosen column read into the recording's unit.
#[derive(Debug, Clone)]
pub struct Channel {
    /// The header as written.
    pub header: String,
    /// 0-based column index.
    pub index: usize,
    pub unit: Unit,
    /// Where the unit came from (`header`, `units row`, `--units`).
    pub unit_source: &'static str,
    /// Values in s, mm or N.
    pub values: Vec<f64>,
}

/// The three channels of an import (time optional).
pub struct Channels {
    pub time: Option<Channel>,
    pub displacement: Channel,
    pub force: Channel,
    /// Source line (or sheet row) of each value.
    pub lines: Vec<usize>,
    /// Other headers that also matched a quantity and were not used.
    pub also_matched: Vec<String>,
}

/// What the command line asked for.
#[derive(Debug, Clone, Default)]
pub struct ColumnChoice {
    pub time: Option<ColumnRef>,
    pub displacement: Option<ColumnRef>,
    pub force: Option<ColumnRef>,
    /// `--units TIME,LENGTH,FORCE`: overrides the units the export states.
    pub units: Option<[Unit; 3]>,
}

fn flag_of(q: Quantity) -> &'static str {
    match q {
        Quantity::Time => "--time-column",
        Quantity::Length => "--displacement-column",
        Quantity::Force => "--force-column",
    }
}

fn aliases(q: Quantity) -> &'static [&'static str] {
    match q {
        Quantity::Time => TIME,
        Quantity::Length => DISPLACEMENT,
        Quantity::Force => FORCE,
    }
}

/// Finds the column for `q`: the flag if given, else the best alias.
fn find(
    table: &Table,
    file: &str,
    q: Quantity,
    wanted: &Option<ColumnRef>,
    taken: &[usize],
) -> Result<Option<usize>, ImportError> {
    let names: Vec<String> = table.header.iter().map(|h| normalise(&split_header(h).0)).collect();
    let whole: Vec<String> = table.header.iter().map(|h| normalise(h)).collect();
    match wanted {
        Some(ColumnRef::Index(i)) => {
            if *i == 0 || *i > table.header.len() {
                return Err(ImportError::NoColumn {
                    place: table.place(file, table.header_line),
                    what: format!("{} {i}: the header has {} columns (1-based)", flag_of(q), table.header.len()),
                    header: echo_within(&table.header.join(" | "), ECHO_LINE_CHARS),
                });
            }
            Ok(Some(i - 1))
        }
        Some(ColumnRef::Name(n)) => {
            let want = normalise(n);
            let found = whole
                .iter()
                .position(|h| *h == want)
                .or_else(|| names.iter().position(|h| *h == normalise(&split_header(n).0)));
            found.map(Some).ok_or_else(|| ImportError::NoColumn {
                place: table.place(file, table.header_line),
                what: format!("{} `{n}`: no such column", flag_of(q)),
                header: echo_within(&table.header.join(" | "), ECHO_LINE_CHARS),
            })
        }
        None => {
            for alias in aliases(q) {
                if let Some(i) =
                    (0..names.len()).find(|&i| !taken.contains(&i) && (names[i] == *alias || whole[i] == *alias))
                {
                    return Ok(Some(i));
                }
            }
            Ok(None)
        }
    }
}

/// The unit of column `index`: `--units` if given, else the units row,
/// else the header; none, or one we do not know, is an error naming it.
fn unit_of(
    table: &Table,
    file: &str,
    index: usize,
    q: Quantity,
    choice: &ColumnChoice,
) -> Result<(Unit, &'static str), ImportError> {
    let header = &table.header[index];
    if let Some(units) = &choice.units {
        let u = units[match q {
            Quantity::Time => 0,
            Quantity::Length => 1,
            Quantity::Force => 2,
        }];
        return Ok((u, "--units"));
    }
    let from_row = table
        .units
        .as_ref()
        .and_then(|u| u.get(index))
        .map(|s| strip_brackets(s).to_string())
        .filter(|s| !s.is_empty());
    let (written, source) = match (from_row, split_header(header).1) {
        (Some(u), _) => (u, "units row"),
        (None, Some(u)) => (u, "header"),
        (None, None) => {
            return Err(ImportError::MissingUnit { place: table.place(file, table.header_line), column: echo(header) })
        }
    };
    match parse_unit(&written) {
        Some(u) if u.quantity == q => Ok((u, source)),
        Some(u) => Err(ImportError::UnknownUnit {
            place: table.place(file, table.header_line),
            column: echo(header),
            unit: echo(&written),
            why: format!("it is a {:?} unit ({}) but the column is used as {:?}", u.quantity, u.symbol, q),
        }),
        None => Err(ImportError::UnknownUnit {
            place: table.place(file, table.header_line),
            column: echo(header),
            unit: echo(&written),
            why: format!("not a {:?} unit keyhole knows (known: {})", q, known_units()),
        }),
    }
}

/// Chooses the columns and reads them. Displacement and force are
/// required; time is used when a column is found or named.
pub fn extract(table: &Table, file: &str, choice: &ColumnChoice) -> Result<Channels, ImportError> {
    let mut taken = Vec::new();
    let time = find(table, file, Quantity::Time, &choice.time, &taken)?;
    taken.extend(time);
    let displacement = find(table, file, Quantity::Length, &choice.displacement, &taken)?;
    taken.extend(displacement);
    let force = find(table, file, Quantity::Force, &choice.force, &taken)?;
    let missing = |q: Quantity| ImportError::NoColumn {
        place: table.place(file, table.header_line),
        what: format!(
            "no {} column recognised; name it with {} NAME|N",
            if q == Quantity::Length { "displacement" } else { "force" },
            flag_of(q)
        ),
        header: echo_within(&table.header.join(" | "), ECHO_LINE_CHARS),
    };
    let displacement = displacement.ok_or_else(|| missing(Quantity::Length))?;
    let force = force.ok_or_else(|| missing(Quantity::Force))?;
    let mut chosen = vec![displacement, force];
    chosen.extend(time);
    let also_matched = table
        .header
        .iter()
        .enumerate()
        .filter(|(i, h)| {
            let n = normalise(&split_header(h).0);
            !chosen.contains(i) && [TIME, DISPLACEMENT, FORCE].iter().any(|list| list.contains(&n.as_str()))
        })
        .map(|(_, h)| h.clone())
        .collect();
    let read = |index: usize, q: Quantity| -> Result<Channel, ImportError> {
        let (unit, unit_source) = unit_of(table, file, index, q, choice)?;
        let mut values = Vec::with_capacity(table.rows.len());
        for row in &table.rows {
            let cell = row.cells.get(index).map(String::as_str).unwrap_or("");
            let v = parse_number(cell, table.decimal).ok_or_else(|| ImportError::Cell {
                place: table.place(file, row.line),
                column: format!("{} `{}`", index + 1, echo(&table.header[index])),
                value: echo(cell),
                reason: if cell.is_empty() {
                    "empty cell".into()
                } else {
                    format!("not a number (decimal {})", table.decimal.id())
                },
            })?;
            values.push(v * unit.factor);
        }
        Ok(Channel { header: table.header[index].clone(), index, unit, unit_source, values })
    };
    Ok(Channels {
        time: time.map(|i| read(i, Quantity::Time)).transpose()?,
        displacement: read(displacement, Quantity::Length)?,
        force: read(force, Quantity::Force)?,
        lines: table.rows.iter().map(|r| r.line).collect(),
        also_matched,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn localised_headers_normalise_to_the_alias_lists() {
        assert_eq!(normalise("Prüfzeit"), "prufzeit");
        assert_eq!(normalise("Temps d’essai"), "temps d'essai");
        assert_eq!(normalise("  Force   standard "), "force standard");
        for h in ["Prüfzeit", "Temps d'essai", "Time", "Zeit"] {
            assert!(TIME.contains(&normalise(h).as_str()), "{h}");
        }
        for h in ["Standardkraft", "Force standard", "Load", "Fz"] {
            assert!(FORCE.contains(&normalise(h).as_str()), "{h}");
        }
        for h in ["Allongement", "Dehnung", "Extension", "Position (z)", "Déplacement"] {
            assert!(DISPLACEMENT.contains(&normalise(h).as_str()), "{h}");
        }
    }
}
