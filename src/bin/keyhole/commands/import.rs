//! `keyhole import`: a testing-machine export converted into a keyhole
//! recording with provenance, and the flags every command that reads an
//! export shares ([`ExportArgs`]: format, sheet, columns, units, sign,
//! contact and the geometry the recording needs).

use crate::args::FitGeometry;
use anyhow::{bail, Context, Result};
use clap::Args;
use keyhole::io::import::{
    self, units, ColumnChoice, ColumnRef, Contact, Decimal, Format, ImportOptions, Invert, Setup, SheetChoice,
};
use keyhole::io::recording::{Base, BulkRig, BulkShape};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct ImportArgs {
    /// The export (Instron CSV, Zwick xlsx/CSV/TXT, Mach-1 or CellScale text, any CSV/TSV).
    pub export: PathBuf,
    /// The recording to write (with `--sheet all`: one file per sheet, `STEM_SHEET.csv`).
    #[arg(long)]
    pub out: PathBuf,
    /// Which experiment (needed: the recording format requires its geometry).
    #[arg(long, value_enum)]
    pub geometry: Option<FitGeometry>,
    #[command(flatten)]
    pub export_args: ExportArgs,
    /// Overwrite an existing output file.
    #[arg(long)]
    pub force: bool,
}

/// How to read a machine export, shared by `import`, `fit` and `diagnose`.
#[derive(Args, Clone, Default)]
pub struct ExportArgs {
    /// Export format: auto, instron, zwick, mach1, cellscale or csv.
    #[arg(long, default_value = "auto", value_parser = ["auto", "instron", "zwick", "mach1", "cellscale", "csv"])]
    pub format: String,
    /// Workbook sheet: a name, a 1-based number, or `all` (import only).
    #[arg(long, value_name = "NAME|N|all")]
    pub sheet: Option<String>,
    /// The time column (header name or 1-based index; default: recognised from the header).
    #[arg(long, value_name = "NAME|N")]
    pub time_column: Option<String>,
    /// The displacement column (header name or 1-based index).
    #[arg(long, value_name = "NAME|N")]
    pub displacement_column: Option<String>,
    /// The force column (header name or 1-based index).
    #[arg(long, value_name = "NAME|N")]
    pub force_column: Option<String>,
    /// Units of time, length and force, overriding the export's (e.g. `s,mm,N`, `s,um,gf`).
    #[arg(long, value_name = "TIME,LENGTH,FORCE")]
    pub units: Option<String>,
    /// Make loading force and depth positive: auto (from the data), yes (negate both), no.
    #[arg(long, default_value = "auto", value_parser = ["auto", "yes", "no"])]
    pub invert: String,
    /// First contact: auto (force rising above the approach's noise floor), none, or a position in mm.
    #[arg(long, default_value = "auto", value_name = "auto|none|MM")]
    pub contact: String,
    /// Decimal mark of the numbers: auto, point or comma.
    #[arg(long, default_value = "auto", value_parser = ["auto", "point", "comma"])]
    pub decimal: String,
    /// Indentation: radius a of the flat probe (mm).
    #[arg(long)]
    pub probe_radius_mm: Option<f64>,
    /// Indentation: radius A of the clamped membrane (mm).
    #[arg(long)]
    pub clamp_radius_mm: Option<f64>,
    /// Compression: radius r0 of the capsule (mm).
    #[arg(long)]
    pub capsule_radius_mm: Option<f64>,
    /// Compression: pre-inflation stretch (default 1).
    #[arg(long)]
    pub prestretch: Option<f64>,
    /// Bulk: radius of the sphere or flat punch (mm).
    #[arg(long)]
    pub indenter_radius_mm: Option<f64>,
    /// Bulk: specimen thickness (mm); absent: a half-space.
    #[arg(long)]
    pub specimen_thickness_mm: Option<f64>,
    /// Bulk: specimen base, bonded or sliding (default bonded).
    #[arg(long, value_parser = ["bonded", "sliding"])]
    pub base: Option<String>,
}

impl ExportArgs {
    /// Whether any geometry flag was given (so a non-recording may be read as an export).
    pub fn has_geometry(&self) -> bool {
        self.probe_radius_mm.is_some() || self.capsule_radius_mm.is_some() || self.indenter_radius_mm.is_some()
    }

    /// The library's options; `geometry` from `--geometry` (or inferred from the radii given).
    pub fn options(&self, geometry: Option<FitGeometry>) -> Result<ImportOptions> {
        let setup = self.setup(geometry)?;
        let format = match self.format.as_str() {
            "instron" => Format::Instron,
            "zwick" => Format::Zwick,
            "mach1" => Format::Mach1,
            "cellscale" => Format::CellScale,
            "csv" => Format::Csv,
            _ => Format::Auto,
        };
        let invert = match self.invert.as_str() {
            "yes" => Invert::Yes,
            "no" => Invert::No,
            _ => Invert::Auto,
        };
        let units = self.units.as_deref().map(units::parse_units_flag).transpose().map_err(anyhow::Error::msg)?;
        Ok(ImportOptions {
            format,
            sheet: self.sheet.as_deref().map(SheetChoice::parse),
            columns: ColumnChoice {
                time: self.time_column.as_deref().map(ColumnRef::parse),
                displacement: self.displacement_column.as_deref().map(ColumnRef::parse),
                force: self.force_column.as_deref().map(ColumnRef::parse),
                units,
            },
            invert,
            contact: Contact::parse(&self.contact).map_err(anyhow::Error::msg)?,
            decimal: match self.decimal.as_str() {
                "point" => Some(Decimal::Point),
                "comma" => Some(Decimal::Comma),
                _ => None,
            },
            setup,
        })
    }

    fn setup(&self, geometry: Option<FitGeometry>) -> Result<Setup> {
        let geometry = match geometry {
            Some(g) => g,
            None if self.indenter_radius_mm.is_some() => {
                bail!("--indenter-radius-mm: say which indenter with --geometry bulk-sphere or --geometry bulk-punch")
            }
            None if self.capsule_radius_mm.is_some() => FitGeometry::Compression,
            None if self.probe_radius_mm.is_some() || self.clamp_radius_mm.is_some() => FitGeometry::Indentation,
            None => bail!(
                "the recording needs its geometry: --geometry indentation --probe-radius-mm A --clamp-radius-mm B, \
                 --geometry bulk-sphere|bulk-punch --indenter-radius-mm R [--specimen-thickness-mm H] [--base bonded|sliding], \
                 or --geometry compression --capsule-radius-mm R0"
            ),
        };
        let need = |v: Option<f64>, flag: &str| -> Result<f64> {
            match v {
                Some(x) if x.is_finite() && x > 0.0 => Ok(x),
                Some(x) => bail!("{flag} {x}: must be a positive number of millimetres"),
                None => bail!("--geometry {}: give {flag}", geometry_id(geometry)),
            }
        };
        Ok(match geometry {
            FitGeometry::Indentation => Setup::Indentation {
                probe_radius_mm: need(self.probe_radius_mm, "--probe-radius-mm")?,
                clamp_radius_mm: need(self.clamp_radius_mm, "--clamp-radius-mm")?,
            },
            FitGeometry::Compression => Setup::Compression {
                capsule_radius_mm: need(self.capsule_radius_mm, "--capsule-radius-mm")?,
                prestretch: self.prestretch.unwrap_or(1.0),
            },
            FitGeometry::BulkSphere | FitGeometry::BulkPunch => Setup::Bulk(BulkRig {
                shape: if geometry == FitGeometry::BulkSphere { BulkShape::Sphere } else { BulkShape::Punch },
                indenter_radius_mm: need(self.indenter_radius_mm, "--indenter-radius-mm")?,
                specimen_thickness_mm: self
                    .specimen_thickness_mm
                    .map(|h| need(Some(h), "--specimen-thickness-mm"))
                    .transpose()?,
                base: self.base.as_deref().and_then(Base::parse).unwrap_or(Base::Bonded),
            }),
        })
    }
}

fn geometry_id(g: FitGeometry) -> &'static str {
    match g {
        FitGeometry::Indentation => "indentation",
        FitGeometry::Compression => "compression",
        FitGeometry::BulkSphere => "bulk-sphere",
        FitGeometry::BulkPunch => "bulk-punch",
    }
}

pub fn run(a: ImportArgs) -> Result<()> {
    let options = a.export_args.options(a.geometry)?;
    let imported = import::import_file(&a.export, &options)?;
    let many = imported.len() > 1;
    for one in &imported {
        let out = match (&one.sheet, many) {
            (Some(sheet), true) => sheet_path(&a.out, sheet),
            _ => a.out.clone(),
        };
        for note in &one.notes {
            eprintln!("keyhole: {note}");
        }
        one.recording.write(&out, a.force).with_context(|| format!("importing {}", a.export.display()))?;
        say!(
            "wrote {} ({} rows from {}{})",
            out.display(),
            one.recording.len(),
            a.export.display(),
            one.sheet.as_deref().map(|s| format!(", sheet `{s}`")).unwrap_or_default()
        );
    }
    Ok(())
}

/// `rec.csv` + sheet `Probe 1` → `rec_Probe_1.csv`.
fn sheet_path(out: &Path, sheet: &str) -> PathBuf {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let clean: String = sheet.chars().map(|c| if c.is_alphanumeric() || c == '-' { c } else { '_' }).collect();
    let ext = out.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_else(|| "csv".into());
    out.with_file_name(format!("{stem}_{clean}.{ext}"))
}
