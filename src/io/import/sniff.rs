//! Format auto-detection (`--format auto`): an `.xlsx`/`.xls` workbook (a
//! ZIP or OLE signature) is a Zwick/Roell testXpert export; text with a
//! `<DATA>` tag is Mach-1; `Time_S`/`Force_` headers are CellScale; a
//! header with Instron's names over a parenthesised units row is Bluehill;
//! testXpert's localised headers are Zwick; anything else is generic CSV.

use super::{cellscale, instron, mach1, zwick, Format};

/// A workbook file (ZIP for xlsx, OLE compound document for xls).
pub fn is_workbook(bytes: &[u8]) -> bool {
    bytes.starts_with(b"PK\x03\x04") || bytes.starts_with(&[0xD0, 0xCF, 0x11, 0xE0])
}

/// The format of an export.
pub fn detect(bytes: &[u8], text: Option<&str>) -> Format {
    if is_workbook(bytes) {
        return Format::Zwick;
    }
    let Some(text) = text else { return Format::Csv };
    if mach1::looks_like(text) {
        Format::Mach1
    } else if cellscale::looks_like(text) {
        Format::CellScale
    } else if instron::looks_like(text) {
        Format::Instron
    } else if zwick::looks_like(text) {
        Format::Zwick
    } else {
        Format::Csv
    }
}
