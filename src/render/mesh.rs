//! CPU-side geometry of the laparoscopic view: the organ surface with
//! per-frame normals, instruments, and the abdominal cavity, as vertex and
//! index lists ready for the GPU.

use crate::sim::instrument::TrocarPose;
use glam::{DQuat, DVec3};

/// Material kinds as the shader knows them (`material.x`).
pub const TISSUE: f32 = 0.0;
pub const METAL: f32 = 1.0;
pub const CAVITY: f32 = 2.0;

/// One vertex: position (mm), unit normal, linear RGBA colour, material
/// (`kind`, specular strength, wet sheen, 1 for the procedural tissue
/// texture) and the point's rest position (mm), where the texture is
/// looked up so that it moves with the tissue.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub color: [f32; 4],
    pub material: [f32; 4],
    pub surface: [f32; 3],
}

/// Triangles to draw.
#[derive(Debug, Clone, Default)]
pub struct DrawMesh {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
}

impl DrawMesh {
    /// Appends `other`, re-basing its indices.
    pub fn append(&mut self, other: DrawMesh) {
        let base = self.vertices.len() as u32;
        self.vertices.extend(other.vertices);
        self.indices.extend(other.indices.into_iter().map(|i| i + base));
    }

    /// The same surface seen from inside: normals reversed and every
    /// triangle wound the other way (a room's walls from a closed solid).
    pub fn turned_inside_out(mut self) -> DrawMesh {
        for v in &mut self.vertices {
            v.normal = v.normal.map(|c| -c);
        }
        for t in self.indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        self
    }

    fn push(&mut self, p: DVec3, n: DVec3, color: [f32; 4], material: [f32; 4]) -> u32 {
        let position = p.as_vec3().to_array();
        self.vertices.push(Vertex { position, normal: n.as_vec3().to_array(), color, material, surface: position });
        self.vertices.len() as u32 - 1
    }
}

/// Linear-space colour of spleen serosa (dark red-purple).
pub const SPLEEN_COLOUR: [f32; 4] = [0.30, 0.035, 0.06, 1.0];

/// Area-weighted vertex normals of a triangle surface: recomputed every
/// frame from the deforming capsule so that lighting follows indentation.
pub fn vertex_normals(x: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<glam::Vec3> {
    let mut n = vec![glam::Vec3::ZERO; x.len()];
    for t in triangles {
        let p = |k: u32| glam::Vec3::from(x[k as usize]);
        // The cross product's length is twice the area: area weighting for free.
        let face = (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
        for &k in t {
            n[k as usize] += face;
        }
    }
    n.into_iter().map(|v| v.try_normalize().unwrap_or(glam::Vec3::Z)).collect()
}

/// Colour for a tension ratio `r` (tension over the damage threshold):
/// blue (slack) → green (half) → yellow (80 %) → red (at or above threshold).
pub fn tension_colour(r: f64) -> [f32; 4] {
    let stops =
        [(0.0, [0.05, 0.15, 0.80]), (0.5, [0.05, 0.70, 0.15]), (0.8, [0.95, 0.80, 0.05]), (1.0, [1.00, 0.03, 0.03])];
    let r = if r.is_finite() { r.max(0.0) } else { 1.0 };
    for w in stops.windows(2) {
        let ((r0, c0), (r1, c1)) = (w[0], w[1]);
        if r <= r1 {
            let t = ((r - r0) / (r1 - r0)) as f32;
            return [c0[0] + t * (c1[0] - c0[0]), c0[1] + t * (c1[1] - c0[1]), c0[2] + t * (c1[2] - c0[2]), 1.0];
        }
    }
    let c = stops[3].1;
    [c[0], c[1], c[2], 1.0]
}

/// The organ's capsule at vertex positions `x` (rest positions `rest`):
/// smooth normals, textured tissue colour or, with `tension` (one ratio per
/// triangle), the tension colour map averaged onto the vertices, untextured.
pub fn organ(x: &[[f32; 3]], rest: &[[f32; 3]], triangles: &[[u32; 3]], tension: Option<&[f32]>) -> DrawMesh {
    let normals = vertex_normals(x, triangles);
    // No rest frame given for every vertex: the texture is looked up where it is.
    let rest = if rest.len() == x.len() { rest } else { x };
    let colours: Vec<[f32; 4]> = match tension {
        Some(ratios) => {
            let mut sum = vec![0.0f64; x.len()];
            let mut count = vec![0u32; x.len()];
            for (t, r) in triangles.iter().zip(ratios) {
                for &k in t {
                    sum[k as usize] += *r as f64;
                    count[k as usize] += 1;
                }
            }
            sum.iter().zip(&count).map(|(s, &c)| tension_colour(if c > 0 { s / c as f64 } else { 0.0 })).collect()
        }
        None => vec![SPLEEN_COLOUR; x.len()],
    };
    let material = [TISSUE, 1.0, 1.0, if tension.is_some() { 0.0 } else { 1.0 }];
    let vertices = x
        .iter()
        .zip(&normals)
        .zip(&colours)
        .zip(rest)
        .map(|(((p, n), c), r)| Vertex { position: *p, normal: n.to_array(), color: *c, material, surface: *r })
        .collect();
    let indices = triangles.iter().flatten().copied().collect();
    DrawMesh { vertices, indices }
}

/// Any unit vector perpendicular to `d`.
fn perpendicular(d: DVec3) -> DVec3 {
    let other = if d.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    d.cross(other).normalize()
}

/// A UV sphere, outward (see [`DrawMesh::turned_inside_out`] for inside).
pub fn sphere(centre: DVec3, radii: DVec3, segments: usize, colour: [f32; 4], material: [f32; 4]) -> DrawMesh {
    let mut g = DrawMesh::default();
    let (rings, sectors) = (segments, 2 * segments);
    for i in 0..=rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..=sectors {
            let phi = std::f64::consts::TAU * j as f64 / sectors as f64;
            let u = DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
            g.push(centre + u * radii, (u / radii).normalize(), colour, material);
        }
    }
    let row = sectors as u32 + 1;
    for i in 0..rings as u32 {
        for j in 0..sectors as u32 {
            let (a, b, c, d) = (i * row + j, i * row + j + 1, (i + 1) * row + j, (i + 1) * row + j + 1);
            g.indices.extend([a, c, b, b, c, d]);
        }
    }
    g
}

/// A capped cylinder from `a` to `b`.
pub fn cylinder(a: DVec3, b: DVec3, radius: f64, segments: usize, colour: [f32; 4], material: [f32; 4]) -> DrawMesh {
    let mut g = DrawMesh::default();
    let axis = (b - a).try_normalize().unwrap_or(DVec3::Z);
    let u = perpendicular(axis);
    let v = axis.cross(u);
    for j in 0..=segments {
        let phi = std::f64::consts::TAU * j as f64 / segments as f64;
        let n = u * phi.cos() + v * phi.sin();
        g.push(a + n * radius, n, colour, material);
        g.push(b + n * radius, n, colour, material);
    }
    for j in 0..segments as u32 {
        let (a0, b0, a1, b1) = (2 * j, 2 * j + 1, 2 * j + 2, 2 * j + 3);
        g.indices.extend([a0, a1, b0, b0, a1, b1]);
    }
    for (centre, n) in [(a, -axis), (b, axis)] {
        let c = g.push(centre, n, colour, material);
        let first = g.vertices.len() as u32;
        for j in 0..=segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            g.push(centre + (u * phi.cos() + v * phi.sin()) * radius, n, colour, material);
        }
        for j in 0..segments as u32 {
            if n.dot(axis) > 0.0 {
                g.indices.extend([c, first + j, first + j + 1]);
            } else {
                g.indices.extend([c, first + j + 1, first + j]);
            }
        }
    }
    g
}

/// An oriented box: `centre`, half extents along the rotated axes.
pub fn cuboid(centre: DVec3, half: DVec3, rotation: DQuat, colour: [f32; 4], material: [f32; 4]) -> DrawMesh {
    let mut g = DrawMesh::default();
    let axes = [rotation * DVec3::X, rotation * DVec3::Y, rotation * DVec3::Z];
    for (k, sign) in [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0), (2, -1.0)] {
        let n = axes[k] * sign;
        let (s, t) = (axes[(k + 1) % 3] * half[(k + 1) % 3], axes[(k + 2) % 3] * half[(k + 2) % 3]);
        let c = centre + n * half[k];
        let base = g.vertices.len() as u32;
        for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            g.push(c + s * a + t * b, n, colour, material);
        }
        // Counter-clockwise seen from outside when s × t is along n.
        if s.cross(t).dot(n) > 0.0 {
            g.indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
        } else {
            g.indices.extend([base, base + 2, base + 1, base, base + 3, base + 2]);
        }
    }
    g
}

/// What an instrument looks like on screen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InstrumentLook {
    /// A ball-tipped probe.
    BallProbe { radius: f64 },
    /// A flat-ended probe.
    FlatProbe { radius: f64 },
    /// A grasper: two jaws opening by the pose's jaw angle.
    Grasper { jaw_length: f64 },
}

/// Steel of the tips and the black insulation of the shafts.
const STEEL: [f32; 4] = [0.62, 0.63, 0.66, 1.0];
const SHAFT: [f32; 4] = [0.04, 0.04, 0.045, 1.0];
/// Radius of a 5 mm laparoscopic instrument shaft.
pub const SHAFT_RADIUS: f64 = 2.5;

/// An instrument on its trocar pose: the insulated shaft from beyond the
/// port to the tip, and a metal tip.
pub fn instrument(pose: &TrocarPose, look: InstrumentLook) -> DrawMesh {
    let metal = [METAL, 1.0, 0.0, 0.0];
    let d = pose.direction.normalize();
    let tip = pose.tip();
    let tip_len = match look {
        InstrumentLook::BallProbe { radius } => 2.0 * radius,
        InstrumentLook::FlatProbe { .. } => 10.0,
        InstrumentLook::Grasper { jaw_length } => jaw_length,
    };
    let back = pose.pivot - d * 40.0;
    let mut g = DrawMesh::default();
    match look {
        InstrumentLook::BallProbe { radius } => {
            let neck = tip - d * radius;
            g.append(cylinder(back, neck, SHAFT_RADIUS.min(radius), 16, SHAFT, metal));
            g.append(sphere(neck, DVec3::splat(radius), 16, STEEL, metal));
        }
        InstrumentLook::FlatProbe { radius } => {
            g.append(cylinder(back, tip - d * tip_len, SHAFT_RADIUS, 16, SHAFT, metal));
            g.append(cylinder(tip - d * tip_len, tip, radius, 24, STEEL, metal));
        }
        InstrumentLook::Grasper { jaw_length } => {
            let hinge = tip - d * jaw_length;
            g.append(cylinder(back, hinge, SHAFT_RADIUS, 16, SHAFT, metal));
            g.append(sphere(hinge, DVec3::splat(SHAFT_RADIUS), 8, STEEL, metal));
            // Jaws open in the plane set by the roll.
            let side = DQuat::from_axis_angle(d, pose.roll) * perpendicular(d);
            let hinge_axis = d.cross(side).normalize();
            for sign in [1.0, -1.0] {
                let open = DQuat::from_axis_angle(hinge_axis, sign * 0.5 * pose.jaw.max(0.0));
                let dir = open * d;
                let centre = hinge + dir * (0.5 * jaw_length) + side * (sign * 0.6);
                let rot = DQuat::from_rotation_arc(DVec3::Z, dir);
                let rot = DQuat::from_rotation_arc(rot * DVec3::X, side) * rot;
                g.append(cuboid(centre, DVec3::new(0.6, 1.8, 0.5 * jaw_length), rot, STEEL, metal));
            }
        }
    }
    g
}

/// Deterministic per-vertex variation of a colour (mottled tissue).
fn mottle(p: DVec3, c: [f32; 4], amount: f32) -> [f32; 4] {
    let h = ((p.x * 12.9898 + p.y * 78.233 + p.z * 37.719).sin() * 43758.5453).fract().abs() as f32;
    let s = 1.0 - amount + 2.0 * amount * h;
    [c[0] * s, c[1] * s, c[2] * s, 1.0]
}

/// The abdominal cavity around an organ with bounding box `lo`..`hi`: the
/// peritoneum as an ellipsoid seen from inside, plus the rigid
/// surroundings (balls and boxes from the rigid world) — except those above
/// the organ: the abdominal wall is where the scope and ports enter, and
/// the peritoneum already draws it.
pub fn cavity(lo: DVec3, hi: DVec3, surroundings: &[Solid]) -> DrawMesh {
    let centre = 0.5 * (lo + hi);
    let size = hi - lo;
    let wall = [CAVITY, 0.6, 0.0, 0.0];
    let mut shell = sphere(
        centre + DVec3::new(0.0, 0.0, 0.2 * size.z),
        DVec3::new(1.6 * size.x.max(size.y), 1.6 * size.x.max(size.y), 1.2 * size.z + 80.0),
        48,
        [0.55, 0.20, 0.18, 1.0],
        wall,
    )
    .turned_inside_out();
    for v in &mut shell.vertices {
        v.color = mottle(DVec3::from(v.position.map(|c| c as f64)), v.color, 0.25);
    }
    let mut g = shell;
    for s in surroundings.iter().filter(|s| !matches!(s, Solid::Cuboid { centre, .. } if centre.z > hi.z)) {
        g.append(match *s {
            Solid::Ball { centre, radius } => sphere(centre, DVec3::splat(radius), 24, [0.30, 0.06, 0.05, 1.0], wall),
            Solid::Cuboid { centre, half, rotation } => cuboid(centre, half, rotation, [0.40, 0.16, 0.14, 1.0], wall),
        });
    }
    g
}

/// A rigid surrounding shape, as read from the rigid world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solid {
    Ball { centre: DVec3, radius: f64 },
    Cuboid { centre: DVec3, half: DVec3, rotation: DQuat },
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Outward winding: the signed volume of a closed mesh is positive.
    fn signed_volume(g: &DrawMesh) -> f64 {
        g.indices
            .chunks(3)
            .map(|t| {
                let p = |i: u32| DVec3::from(g.vertices[i as usize].position.map(|c| c as f64));
                p(t[0]).dot(p(t[1]).cross(p(t[2]))) / 6.0
            })
            .sum()
    }

    #[test]
    fn primitives_are_closed_and_outward() {
        let m = [METAL, 1.0, 0.0, 0.0];
        let s = sphere(DVec3::new(1.0, 2.0, 3.0), DVec3::splat(2.0), 32, STEEL, m);
        let v = signed_volume(&s);
        assert!((v - 4.0 / 3.0 * std::f64::consts::PI * 8.0).abs() < 0.02 * v, "sphere {v}");
        let inward = sphere(DVec3::ZERO, DVec3::splat(2.0), 32, STEEL, m).turned_inside_out();
        assert!(signed_volume(&inward) < 0.0);
        let n = |m: &DrawMesh| glam::Vec3::from(m.vertices[40].normal);
        let outward = sphere(DVec3::ZERO, DVec3::splat(2.0), 32, STEEL, m);
        assert_eq!(n(&inward), -n(&outward), "inside out, the normals point in");
        let c = cylinder(DVec3::ZERO, DVec3::new(0.0, 0.0, 10.0), 1.0, 64, STEEL, m);
        let v = signed_volume(&c);
        assert!((v - std::f64::consts::PI * 10.0).abs() < 0.01 * v, "cylinder {v}");
        let b = cuboid(DVec3::ONE, DVec3::new(1.0, 2.0, 3.0), DQuat::from_rotation_x(0.3), STEEL, m);
        assert!((signed_volume(&b) - 48.0).abs() < 1e-3);
    }

    #[test]
    fn the_capsule_texture_is_looked_up_at_rest_and_tension_colours_replace_it() {
        let x = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]];
        let rest = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let g = organ(&x, &rest, &[[0, 1, 2]], None);
        for (v, r) in g.vertices.iter().zip(&rest) {
            assert_eq!(v.surface, *r, "the texture moves with the tissue");
            assert_eq!(v.material, [TISSUE, 1.0, 1.0, 1.0]);
        }
        let t = organ(&x, &rest, &[[0, 1, 2]], Some(&[0.5]));
        assert!(t.vertices.iter().all(|v| v.material[3] == 0.0 && v.color == tension_colour(0.5)));
        // No rest frame for every vertex: looked up where it is.
        assert_eq!(organ(&x, &rest[..2], &[[0, 1, 2]], None).vertices[2].surface, x[2]);
    }

    #[test]
    fn normals_of_a_flat_patch_point_up_and_tension_colours_run_blue_to_red() {
        let x = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
        let n = vertex_normals(&x, &[[0, 1, 2], [1, 3, 2]]);
        assert!(n.iter().all(|v| (*v - glam::Vec3::Z).length() < 1e-6));
        let slack = tension_colour(0.0);
        let torn = tension_colour(1.5);
        assert!(slack[2] > slack[0] && torn[0] > 0.9 && torn[1] < 0.1);
        assert_eq!(tension_colour(f64::NAN), tension_colour(1.0));
    }
}
