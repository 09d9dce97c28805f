//! Surface meshes of membrane patches and capsules: the triangle mesh type
//! ([`TriMesh`]) and the generated shapes built on it ([`annulus`],
//! [`disc`], [`icosphere`]).

mod shapes;
mod tri_mesh;

pub(crate) use shapes::refine_on_unit_sphere;
pub use shapes::{annulus, cuboid, disc, icosphere};
pub use tri_mesh::TriMesh;
