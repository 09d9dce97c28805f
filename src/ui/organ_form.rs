//! The clinician's "Load organ…" form: a patient's surface file and how to
//! read it (units, an overall length, a part of a multi-part file, the hilum
//! attachment), checked here and handed to the window as an
//! [`OrganSource`], which meshes and checks it as `keyhole --organ` does.

use crate::sim::organ_source::{MeshKind, OrganSource, Units, MAX_ORGAN_MM, MIN_ORGAN_MM};
use std::path::PathBuf;

/// What the form holds between frames.
#[derive(Debug, Clone, Default)]
pub struct OrganForm {
    pub path: String,
    pub units: Units,
    /// Longest extent (mm); empty: from the units.
    pub length_mm: String,
    pub part: String,
    /// `x,y,z` in the file's frame; empty: the README's hilum rule.
    pub attach: String,
    /// Attachment radius (mm); empty: the default.
    pub attach_radius: String,
}

/// An organ the clinician asked for: the source and the attachment radius.
#[derive(Debug, Clone, PartialEq)]
pub struct OrganRequest {
    pub source: OrganSource,
    pub attach_radius: Option<f64>,
}

impl OrganForm {
    /// The request the form describes, or what is wrong with it.
    pub fn request(&self) -> Result<OrganRequest, String> {
        let path = self.path.trim();
        if path.is_empty() {
            return Err("name the organ's surface file (.obj, .stl, .glb, .gltf)".into());
        }
        let number = |field: &str, text: &str| -> Result<Option<f64>, String> {
            let t = text.trim();
            if t.is_empty() {
                return Ok(None);
            }
            match t.parse::<f64>() {
                Ok(v) if v.is_finite() && v > 0.0 => Ok(Some(v)),
                _ => Err(format!("{field} must be a positive number of millimetres, got `{t}`")),
            }
        };
        let length_mm = number("length", &self.length_mm)?;
        if let Some(l) = length_mm {
            if !(MIN_ORGAN_MM..=MAX_ORGAN_MM).contains(&l) {
                return Err(format!("length {l} mm is out of range [{MIN_ORGAN_MM}, {MAX_ORGAN_MM}] mm"));
            }
        }
        let attach_radius = number("attachment radius", &self.attach_radius)?;
        let attach = match self.attach.trim() {
            "" => None,
            t => {
                let v: Vec<f64> = t
                    .split(',')
                    .map(|c| c.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| format!("attachment point must be `x,y,z` in the file's units, got `{t}`"))?;
                match v[..] {
                    [x, y, z] if v.iter().all(|c| c.is_finite()) => Some([x, y, z]),
                    _ => return Err(format!("attachment point must be `x,y,z` in the file's units, got `{t}`")),
                }
            }
        };
        let part = Some(self.part.trim().to_string()).filter(|p| !p.is_empty());
        Ok(OrganRequest {
            source: OrganSource {
                file: Some(PathBuf::from(path)),
                units: self.units,
                length_mm,
                part,
                attach,
                mesh: MeshKind::Graded,
            },
            attach_radius,
        })
    }

    /// Draws the form; returns a request when "Load organ" is pressed
    /// (errors go to `message`).
    pub fn show(&mut self, ui: &mut egui::Ui, message: &mut String) -> Option<OrganRequest> {
        ui.heading("Organ");
        egui::Grid::new("organ form").num_columns(2).show(ui, |ui| {
            ui.label("surface file");
            ui.add(egui::TextEdit::singleline(&mut self.path).hint_text("spleen.obj").desired_width(170.0));
            ui.end_row();
            ui.label("units");
            egui::ComboBox::from_id_salt("organ units").selected_text(units_name(self.units)).show_ui(ui, |ui| {
                for u in [Units::Auto, Units::Mm, Units::Cm, Units::M] {
                    ui.selectable_value(&mut self.units, u, units_name(u));
                }
            });
            ui.end_row();
            ui.label("length (mm)");
            ui.add(egui::TextEdit::singleline(&mut self.length_mm).hint_text("from units").desired_width(80.0));
            ui.end_row();
            ui.label("part");
            ui.add(egui::TextEdit::singleline(&mut self.part).hint_text("the closed one").desired_width(120.0));
            ui.end_row();
            ui.label("attach at");
            ui.add(egui::TextEdit::singleline(&mut self.attach).hint_text("hilum rule").desired_width(120.0));
            ui.end_row();
            ui.label("attach radius (mm)");
            ui.add(egui::TextEdit::singleline(&mut self.attach_radius).hint_text("default").desired_width(80.0));
            ui.end_row();
        });
        if ui.button("Load organ…").clicked() {
            match self.request() {
                Ok(r) => return Some(r),
                Err(e) => *message = e,
            }
        }
        None
    }
}

fn units_name(u: Units) -> &'static str {
    match u {
        Units::Auto => "auto",
        Units::Mm => "mm",
        Units::Cm => "cm",
        Units::M => "m",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_form_becomes_an_organ_source_or_says_what_is_wrong() {
        let mut f = OrganForm { path: " male.obj ".into(), length_mm: "110".into(), ..Default::default() };
        let r = f.request().unwrap();
        assert_eq!(r.source.file, Some(PathBuf::from("male.obj")));
        assert_eq!((r.source.length_mm, r.source.part.clone(), r.source.attach), (Some(110.0), None, None));
        assert_eq!(r.source.mesh, MeshKind::Graded);
        f.attach = "1, 2.5,-3".into();
        f.part = "Spleen".into();
        f.attach_radius = "12".into();
        let r = f.request().unwrap();
        assert_eq!(
            (r.source.attach, r.source.part, r.attach_radius),
            (Some([1.0, 2.5, -3.0]), Some("Spleen".into()), Some(12.0))
        );
        for (field, bad, says) in [
            ("length", "abc", "length must be a positive number"),
            ("length", "5", "out of range [20, 400]"),
            ("attach", "1,2", "`x,y,z`"),
            ("attach", "1,2,nan", "`x,y,z`"),
            ("radius", "-1", "attachment radius must be"),
        ] {
            let mut g = f.clone();
            match field {
                "length" => g.length_mm = bad.into(),
                "attach" => g.attach = bad.into(),
                _ => g.attach_radius = bad.into(),
            }
            let e = g.request().unwrap_err();
            assert!(e.contains(says), "{field}={bad}: {e}");
        }
        assert!(OrganForm::default().request().unwrap_err().contains("surface file"));
    }
}
