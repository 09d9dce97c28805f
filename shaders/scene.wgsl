// Lit scene of the laparoscopic view: tissue, metal instruments, cavity.
//
// The only light is the laparoscope's own (a point light at the scope tip,
// like the fibre-optic ring of a real scope), falling off with distance, so
// near tissue is bright and the cavity fades into the dark.
// Materials (vertex `material.x`): 0 tissue, 1 metal, 2 cavity wall.
// Tissue: Lambert diffuse + Blinn-Phong specular + a "wet sheen" (a very
// sharp second specular lobe plus a Schlick-Fresnel rim), which is what makes
// moist serosa read as wet. Metal: coloured specular with a broad and a
// sharp lobe and a faint environment term.
// `globals.mode` 1 is the mask pass: flat colour per material, no lighting,
// for tests that count organ and instrument pixels.

struct Globals {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    light: vec4<f32>,
    // x: mode (0 lit, 1 mask), y: light intensity
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) material: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) material: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = globals.view_proj * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.color = v.color;
    out.material = v.material;
    return out;
}

fn mask_colour(kind: f32) -> vec3<f32> {
    if kind < 0.5 {
        return vec3<f32>(1.0, 0.0, 0.0);
    }
    if kind < 1.5 {
        return vec3<f32>(0.0, 1.0, 0.0);
    }
    return vec3<f32>(0.0, 0.0, 1.0);
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let kind = in.material.x;
    if globals.params.x > 0.5 {
        return vec4<f32>(mask_colour(kind), 1.0);
    }
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
    let to_light = globals.light.xyz - in.world;
    let dist = length(to_light);
    let l = to_light / dist;
    let view = normalize(globals.eye.xyz - in.world);
    let h = normalize(l + view);
    // Inverse-square fall-off softened so the whole organ stays visible.
    let falloff = globals.params.y / (1.0 + (dist / 120.0) * (dist / 120.0));
    let ndl = max(dot(n, l), 0.0);
    let ndh = max(dot(n, h), 0.0);
    let ndv = max(dot(n, view), 0.0);
    let base = in.color.rgb;
    var colour: vec3<f32>;
    if kind < 0.5 {
        let diffuse = base * ndl;
        let spec = vec3<f32>(0.35) * pow(ndh, 24.0);
        let fresnel = 0.04 + 0.96 * pow(1.0 - ndv, 5.0);
        let sheen = vec3<f32>(1.0, 0.97, 0.95) * (in.material.z * pow(ndh, 400.0) + 0.25 * fresnel * ndl);
        colour = (diffuse + in.material.y * spec + sheen) * falloff + base * 0.04;
    } else if kind < 1.5 {
        let broad = base * pow(ndh, 16.0) * 0.8;
        let sharp = vec3<f32>(1.0) * pow(ndh, 200.0) * 1.5;
        let env = base * (0.15 + 0.25 * pow(1.0 - ndv, 3.0));
        colour = (base * ndl * 0.25 + broad + sharp) * falloff + env * 0.5;
    } else {
        let diffuse = base * ndl;
        let spec = vec3<f32>(0.15) * pow(ndh, 32.0);
        colour = (diffuse + spec) * falloff + base * 0.02;
    }
    return vec4<f32>(colour, 1.0);
}
