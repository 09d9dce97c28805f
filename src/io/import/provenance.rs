//! What an import writes into the recording so that it can be audited:
//! `# source_file`, `# source_format`, `# source_columns` (each recording
//! column with the export column, unit and factor it came from), the sign
//! change, the contact shift and its uncertainty, the force tare, and the
//! vendor metadata it understood (specimen name, rate, machine) beside every
//! preamble pair kept as `vendor_<key>: value`.

use super::columns::Channels;
use super::contact::ContactPoint;
use super::sign::SignChange;
use super::table::Table;
use super::units::parse_unit;

/// Recognised vendor fields.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct VendorFields {
    pub sample: Option<String>,
    pub rate_mm_per_s: Option<f64>,
    pub machine: Option<String>,
}

/// Specimen name, rate and machine from the preamble pairs (English,
/// German and French keys as testing software writes them).
pub fn vendor_fields(meta: &[(String, String)]) -> VendorFields {
    let mut out = VendorFields::default();
    for (k, v) in meta {
        let key = super::columns::normalise(k);
        let value = v.trim().trim_matches('"').trim();
        if value.is_empty() {
            continue;
        }
        let is = |words: &[&str]| words.iter().any(|w| key == *w);
        if out.sample.is_none()
            && is(&[
                "specimen label",
                "specimen name",
                "specimen",
                "sample",
                "sample name",
                "sample id",
                "probenname",
                "probe",
                "probenbezeichnung",
                "eprouvette",
                "nom de l'eprouvette",
                "nom eprouvette",
                "name",
            ])
        {
            out.sample = Some(value.to_string());
        } else if out.rate_mm_per_s.is_none()
            && (key.contains("rate")
                || key.contains("speed")
                || key.contains("geschwindigkeit")
                || key.contains("vitesse")
                || key.contains("velocity"))
        {
            out.rate_mm_per_s = parse_rate(value);
        } else if out.machine.is_none()
            && (key.contains("machine")
                || key.contains("maschine")
                || key.contains("instrument")
                || key == "frame"
                || key.contains("load cell")
                || key.contains("kraftaufnehmer"))
        {
            out.machine = Some(value.to_string());
        }
    }
    out
}

/// `10 mm/min`, `0,5 mm/s`, `1.0 µm/s` → mm/s. `None` if the unit is not a length per time.
pub fn parse_rate(text: &str) -> Option<f64> {
    let t = text.trim().replace(',', ".");
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E'))?;
    let (number, unit) = t.split_at(split);
    let number: f64 = number.trim().parse().ok()?;
    let (length, time) = unit.trim().split_once('/')?;
    let (l, t) = (parse_unit(length)?, parse_unit(time)?);
    use super::units::Quantity::{Length, Time};
    (l.quantity == Length && t.quantity == Time).then(|| number * l.factor / t.factor)
}

fn describe(column: &super::columns::Channel, target: &str, negated: bool) -> String {
    let mut s = format!(
        "{target} <- column {} `{}` [{}, from {}]",
        column.index + 1,
        column.header,
        column.unit.symbol,
        column.unit_source
    );
    if column.unit.factor != 1.0 {
        s.push_str(&format!(" x {}", column.unit.factor));
    }
    if negated {
        s.push_str(" x -1");
    }
    s
}

/// Everything one import records, as `(key, value)` metadata lines.
#[allow(clippy::too_many_arguments)]
pub fn lines(
    file: &str,
    format: &str,
    table: &Table,
    channels: &Channels,
    sign: &SignChange,
    contact: Option<&ContactPoint>,
    dropped: usize,
    encoding: &str,
) -> Vec<(String, String)> {
    let mut out = vec![
        ("source_file".to_string(), file.to_string()),
        (
            "source_format".to_string(),
            match &table.sheet {
                Some(s) => format!("{format} (sheet `{s}`)"),
                None => format.to_string(),
            },
        ),
    ];
    let mut cols = Vec::new();
    if let Some(t) = &channels.time {
        cols.push(describe(t, "time_s", false));
    }
    cols.push(describe(&channels.displacement, "displacement_mm", sign.displacement_negated));
    cols.push(describe(&channels.force, "force_N", sign.force_negated));
    out.push(("source_columns".to_string(), cols.join("; ")));
    out.push((
        "source_reading".to_string(),
        format!(
            "{encoding}; delimiter {}; decimal {}; header at line {}; {} rows (lines {}-{}); {} repeated header block(s) skipped; {} other line(s) skipped",
            match table.delimiter {
                Some('\t') => "tab".to_string(),
                Some(c) => format!("`{c}`"),
                None => "cells".to_string(),
            },
            table.decimal.id(),
            table.header_line,
            channels.lines.len(),
            channels.lines.first().unwrap_or(&0),
            channels.lines.last().unwrap_or(&0),
            table.repeated_headers,
            table.skipped.len()
        ),
    ));
    out.push(("sign".to_string(), sign.how.clone()));
    match contact {
        Some(c) => {
            out.push(("contact_shift_mm".to_string(), format!("{}", c.shift_mm)));
            out.push(("contact_uncertainty_mm".to_string(), format!("{}", c.uncertainty_mm)));
            out.push(("contact_method".to_string(), c.method.clone()));
            if c.baseline_n != 0.0 {
                out.push(("force_tare_N".to_string(), format!("{}", c.baseline_n)));
            }
            if dropped > 0 {
                out.push(("approach_rows_dropped".to_string(), format!("{dropped} (before contact)")));
            }
        }
        None => out.push(("contact_method".to_string(), "none: displacement as exported".to_string())),
    }
    if !channels.also_matched.is_empty() {
        out.push(("source_unused_columns".to_string(), channels.also_matched.join("; ")));
    }
    let vendor = vendor_fields(&table.meta);
    if let Some(m) = vendor.machine {
        out.push(("machine".to_string(), m));
    }
    for (k, v) in table.meta.iter().take(60) {
        let key: String =
            super::columns::normalise(k).chars().map(|c| if c.is_alphanumeric() { c } else { '_' }).collect();
        out.push((format!("vendor_{}", key.trim_matches('_')), v.clone()));
    }
    out
}
