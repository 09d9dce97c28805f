//! Which organ a scene simulates and how it is meshed: the bundled spleen
//! (surface-graded by default, the uniform lattice for comparison) or a
//! patient's surface loaded from a file, brought to millimetres, aligned,
//! meshed surface-graded at the engine benchmark's capsule resolution and
//! attached at its hilum.

use std::path::PathBuf;

use crate::engine::mesh::TriMesh;
use crate::engine::organ::{graded_tets, load_organ_surface, tetrahedralize, BENCHMARK_CAPSULE_NODES};
use crate::sim::spleen::{Attachment, OrganBody, SceneError};

/// How the organ is tetrahedralised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MeshKind {
    /// Graded towards the capsule (the bundled spleen's `spleen_tets`, a
    /// loaded organ's `graded_tets`): about 1,000 capsule nodes, the mesh
    /// the engine benchmark measures.
    #[default]
    Graded,
    /// The uniform body-fitted lattice (`SceneConfig::spacing` mm).
    Lattice,
}

/// The length unit of a loaded surface file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Units {
    Mm,
    Cm,
    M,
    /// From the size: a longest extent below 1 is metres, below 40 is
    /// centimetres, else millimetres (organs are 40 mm to 400 mm long).
    #[default]
    Auto,
}

impl Units {
    /// Millimetres per file unit for a surface whose longest extent is
    /// `extent` file units.
    pub fn mm_per_unit(self, extent: f64) -> f64 {
        match self {
            Units::Mm => 1.0,
            Units::Cm => 10.0,
            Units::M => 1000.0,
            Units::Auto if extent < 1.0 => 1000.0,
            Units::Auto if extent < 40.0 => 10.0,
            Units::Auto => 1.0,
        }
    }
}

/// Where a scene's organ comes from (see the module doc).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OrganSource {
    /// A surface file (OBJ, STL, glTF/GLB); `None`: the bundled spleen.
    pub file: Option<PathBuf>,
    pub units: Units,
    /// Scale the organ to this longest extent (mm, along its principal
    /// axis after alignment) instead of its units.
    pub length_mm: Option<f64>,
    /// The part of a multi-part file to load (`--part`).
    pub part: Option<String>,
    /// Hilum centre in the file's own frame and units (`--attach`);
    /// `None`: the rule of [`hilum_rule`].
    pub attach: Option<[f64; 3]>,
    pub mesh: MeshKind,
}

/// Longest extent accepted for a loaded organ after scaling (mm).
pub const MAX_ORGAN_MM: f64 = 400.0;
/// Shortest.
pub const MIN_ORGAN_MM: f64 = 20.0;

impl OrganSource {
    /// The organ as a soft body. The bundled spleen is meshed by
    /// `spleen_tets` (graded) or at `spacing` mm (lattice, surface
    /// resolution `surface_resolution`); a file as described at
    /// [`OrganSource::load_aligned`] and [`hilum_rule`].
    pub fn build(
        &self,
        surface_resolution: usize,
        spacing: f64,
        attachment: Attachment,
    ) -> Result<OrganBody, SceneError> {
        let Some(path) = &self.file else {
            return Ok(match self.mesh {
                MeshKind::Graded => OrganBody::default_spleen(attachment)?,
                MeshKind::Lattice => OrganBody::bundled_spleen(surface_resolution, spacing, attachment)?,
            });
        };
        let (surface, hilum) = self.load_aligned(path)?;
        let tets = match self.mesh {
            MeshKind::Graded => graded_tets(&surface, BENCHMARK_CAPSULE_NODES)?,
            MeshKind::Lattice => tetrahedralize(&surface, spacing)?,
        };
        let organ = OrganBody::from_tets_attached_at(tets, attachment, hilum);
        if organ.attached.len() < 3 {
            let centre = hilum.unwrap_or_else(|| organ.hilum_point(attachment.radius));
            return Err(SceneError::Attachment { centre, radius: attachment.radius, nodes: organ.attached.len() });
        }
        Ok(organ)
    }

    /// The file's surface, checked ([`load_organ_surface`]), in millimetres
    /// ([`Units`]), centred on its box and turned
    /// onto its principal axes (longest along x, shortest along z, each new
    /// axis on the side of the file's axis of the same name, right-handed),
    /// scaled to `length_mm` along its longest aligned extent if given, and
    /// the `--attach` point carried along.
    pub fn load_aligned(&self, path: &std::path::Path) -> Result<(TriMesh, Option<[f64; 3]>), SceneError> {
        let (mut surface, report) = load_organ_surface(path, self.part.as_deref())?;
        let extent = (0..3).map(|a| report.bbox_max[a] - report.bbox_min[a]).fold(0.0, f64::max);
        if let Some(l) = self.length_mm.filter(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(SceneError::Length(l));
        }
        let factor = self.units.mm_per_unit(extent);
        let centre: [f64; 3] = std::array::from_fn(|a| 0.5 * (report.bbox_min[a] + report.bbox_max[a]));
        let axes = principal_axes(&surface, centre);
        let to_sim = |p: [f64; 3]| -> [f64; 3] {
            let d: [f64; 3] = std::array::from_fn(|a| (p[a] - centre[a]) * factor);
            std::array::from_fn(|k| (0..3).map(|a| axes[k][a] * d[a]).sum())
        };
        surface.vertices.iter_mut().for_each(|v| *v = to_sim(*v));
        // Centred again on the box of the turned surface (the attach point too).
        let (lo, hi) = surface.vertices.iter().fold(([f64::MAX; 3], [f64::MIN; 3]), |(lo, hi), p| {
            (std::array::from_fn(|a| lo[a].min(p[a])), std::array::from_fn(|a| hi[a].max(p[a])))
        });
        let shift: [f64; 3] = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
        // --length-mm: the longest extent of the aligned organ.
        let aligned = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
        let rescale = self.length_mm.map_or(1.0, |l| l / aligned);
        let extent_mm = aligned * rescale;
        if !(MIN_ORGAN_MM..=MAX_ORGAN_MM).contains(&extent_mm) {
            return Err(SceneError::Size {
                path: path.display().to_string(),
                extent_mm,
                units: format!("{:?}", self.units).to_lowercase(),
            });
        }
        let centred = |p: [f64; 3]| -> [f64; 3] { std::array::from_fn(|a| (p[a] - shift[a]) * rescale) };
        surface.vertices.iter_mut().for_each(|v| *v = centred(*v));
        Ok((surface, self.attach.map(|p| centred(to_sim(p)))))
    }
}

/// The rows of a rotation onto the surface's principal axes (area-weighted
/// second moments of its triangle centroids about `centre`), longest first.
fn principal_axes(surface: &TriMesh, centre: [f64; 3]) -> [[f64; 3]; 3] {
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    for t in &surface.triangles {
        let [a, b, c] = t.map(|n| nalgebra::Vector3::from(surface.vertices[n]));
        let area = 0.5 * (b - a).cross(&(c - a)).norm();
        let g = (a + b + c) / 3.0 - nalgebra::Vector3::from(centre);
        m += area * g * g.transpose();
    }
    let eig = nalgebra::SymmetricEigen::new(m);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let axis = |k: usize| -> [f64; 3] {
        let v = eig.eigenvectors.column(order[k]);
        let mut v = [v[0], v[1], v[2]];
        if v[k] < 0.0 {
            v = v.map(|c| -c);
        }
        v
    };
    let (x, z) = (axis(0), axis(2));
    let y = crate::math::cross(z, x);
    [x, y, z]
}

/// The hilum rule for a loaded organ (stated in the README): after
/// alignment the organ lies with its shortest axis vertical; the hilum is
/// taken at the lowest capsule node within the attachment radius of the
/// vertical axis through the centre of its box (the lowest capsule node
/// overall when none is that close), and the capsule nodes within the
/// attachment radius of it are attached. `--attach x,y,z` replaces the
/// point (in the file's frame and units).
pub fn hilum_rule() -> &'static str {
    "the lowest capsule node within the attachment radius of the vertical axis through the organ's centre"
}
