//! The triangle surface mesh.

/// A triangle surface mesh in millimetres.
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[usize; 3]>,
}

impl TriMesh {
    /// The mesh as Wavefront OBJ text (`v` and `f` lines, 1-based indices):
    /// what a surface file a user brings looks like, for tests of the loader.
    pub fn to_obj(&self) -> String {
        let mut text = String::new();
        for v in &self.vertices {
            text += &format!("v {} {} {}\n", v[0], v[1], v[2]);
        }
        for t in &self.triangles {
            text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        text
    }
}
