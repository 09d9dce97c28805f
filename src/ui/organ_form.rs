//! The clinician's "Load organ…" form: a patient's surface file and how to
//! read it (units, an overall length, a part of a multi-part file, the hilum
//! attachment), checked here and handed to the window as an
//! [`OrganSource`], which meshes and checks it as `keyhole --organ` does.

use crate::io::preset::Preset;
use crate::sim::organ_source::{MeshKind, OrganSource, Units, MAX_ORGAN_MM, MIN_ORGAN_MM};
use crate::sim::runtime::SceneConfig;
use crate::sim::spleen::OrganBody;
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

impl OrganRequest {
    /// The scene to restart the physics on: `current` with this organ, its
    /// attachment radius (or the default) and `preset`, and the organ
    /// meshed and checked; the error names the file.
    pub fn scene(&self, current: &SceneConfig, preset: &Preset) -> Result<(SceneConfig, OrganBody), String> {
        let mut scene = SceneConfig { preset: preset.clone(), organ: self.source.clone(), ..current.clone() };
        scene.attachment.radius = self.attach_radius.unwrap_or(SceneConfig::default().attachment.radius);
        let file = self.source.file.clone().unwrap_or_default();
        let organ = scene.build_organ().map_err(|e| format!("{}: {e}", file.display()))?;
        Ok((scene, organ))
    }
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

    /// A 60 mm box written as an OBJ loads into the running scene's
    /// configuration, meshed graded and attached; a missing file and an
    /// open surface are refused with messages naming the file.
    #[test]
    fn a_request_becomes_a_meshed_scene_or_a_message() {
        let dir = std::env::temp_dir().join(format!("keyhole-organ-form-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut mesh = crate::engine::mesh::cuboid([0.0; 3], [60.0, 45.0, 30.0]);
        let good = dir.join("box.obj");
        std::fs::write(&good, mesh.to_obj()).unwrap();
        let open = dir.join("open.obj");
        mesh.triangles.remove(0);
        std::fs::write(&open, mesh.to_obj()).unwrap();
        let form = |path: &std::path::Path| OrganForm {
            path: path.display().to_string(),
            units: Units::Mm,
            attach_radius: "30".into(),
            ..Default::default()
        };
        let current = SceneConfig::default();
        let preset = crate::io::preset::bundled::bundled("cap1").unwrap();
        let (scene, organ) = form(&good).request().unwrap().scene(&current, &preset).unwrap();
        assert_eq!(scene.preset, preset);
        assert_eq!(scene.attachment.radius, 30.0);
        assert_eq!(scene.organ.file.as_deref(), Some(good.as_path()));
        assert!(!organ.tets.tets.is_empty() && !organ.tets.boundary.is_empty());
        let error = |path: &std::path::Path| match form(path).request().unwrap().scene(&current, &preset) {
            Ok(_) => panic!("{} was accepted", path.display()),
            Err(e) => e,
        };
        let missing = error(&dir.join("missing.obj"));
        assert!(missing.contains("missing.obj"), "{missing}");
        let refused = error(&open);
        assert!(refused.contains("open.obj") && refused.contains("edge"), "{refused}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
