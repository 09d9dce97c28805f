// Lit scene of the laparoscopic view: tissue, metal instruments, cavity.
//
// The only light is the laparoscope's own (`render::light`): a spot light on
// the scope's fibre ring, along the view, with a smooth cone and a softened
// inverse-square fall-off, so near tissue is bright and the cavity fades into
// the dark. Instruments cast shadows from it (a shadow map of the
// instruments only, 3x3 bilinear percentage-closer filtering: the fibre
// ring is an area light, so the shadow's edge is soft).
// Materials (vertex `material.x`): 0 tissue, 1 metal, 2 cavity wall.
// Tissue: Lambert diffuse + Blinn-Phong specular + a "wet sheen" (a very
// sharp second specular lobe plus a Schlick-Fresnel rim), which is what makes
// moist serosa read as wet; with `material.w` = 1 its albedo carries a
// procedural texture in the rest frame (`surface`, mm), so it moves with the
// tissue: mottling, fine grain and a network of thin vessels. Metal: coloured
// specular with a broad and a sharp lobe and a faint environment term.
// `globals.params.x` 1 is the mask pass: flat colour per material, no
// lighting, for tests that count organ and instrument pixels.

struct Globals {
    view_proj: mat4x4<f32>,
    light_view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    // xyz: the light's position
    light: vec4<f32>,
    // xyz: the beam's unit axis, w: cos of the cone's outer half-angle
    light_dir: vec4<f32>,
    // x: mode (0 lit, 1 mask), y: intensity, z: cos of the core's half-angle,
    // w: 1 with shadows
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) material: vec4<f32>,
    @location(4) surface: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) material: vec4<f32>,
    @location(4) surface: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = globals.view_proj * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.color = v.color;
    out.material = v.material;
    out.surface = v.surface;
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

// Integer hash of a lattice point to [0, 1] (a pcg3d-style mix).
fn hash(c: vec3<i32>) -> f32 {
    var v = bitcast<vec3<u32>>(c) * 1664525u + vec3<u32>(1013904223u);
    v.x += v.y * v.z;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v = v ^ (v >> vec3<u32>(16u));
    v.x += v.y * v.z;
    return f32(v.x >> 8u) / 16777215.0;
}

// Trilinear value noise with a smooth (C1) blend, in [0, 1].
fn noise(p: vec3<f32>) -> f32 {
    let i = floor(p);
    let f = p - i;
    let u = f * f * (3.0 - 2.0 * f);
    let c = vec3<i32>(i);
    let x00 = mix(hash(c), hash(c + vec3<i32>(1, 0, 0)), u.x);
    let x10 = mix(hash(c + vec3<i32>(0, 1, 0)), hash(c + vec3<i32>(1, 1, 0)), u.x);
    let x01 = mix(hash(c + vec3<i32>(0, 0, 1)), hash(c + vec3<i32>(1, 0, 1)), u.x);
    let x11 = mix(hash(c + vec3<i32>(0, 1, 1)), hash(c + vec3<i32>(1, 1, 1)), u.x);
    return mix(mix(x00, x10, u.y), mix(x01, x11, u.y), u.z);
}

// A thin line where a smooth noise field crosses its mean: on a surface
// these are curves that branch and join, read as vessels under the serosa.
fn ridge(p: vec3<f32>, width: f32) -> f32 {
    let r = abs(2.0 * noise(p) - 1.0);
    return 1.0 - smoothstep(0.0, width, r);
}

// Albedo of serosa at rest-frame point `p` (mm): mottling of a few mm,
// sub-millimetre grain, vessels of about 10 mm spacing and finer ones.
fn tissue_albedo(base: vec3<f32>, p: vec3<f32>) -> vec3<f32> {
    let mottle = 0.65 * noise(p * 0.3) + 0.35 * noise(p * 0.9 + 11.0);
    let grain = noise(p * 3.1 + 5.0);
    var albedo = base * (0.78 + 0.44 * mottle) * (0.94 + 0.12 * grain);
    let warp = noise(p * 0.07 + 23.0) * 3.0;
    let vessel = ridge(p * 0.09 + vec3<f32>(warp), 0.07);
    let capillary = ridge(p * 0.27 + vec3<f32>(2.0 * warp) + 41.0, 0.06);
    let deoxygenated = vec3<f32>(0.12, 0.015, 0.06);
    return mix(albedo, deoxygenated, 0.5 * vessel + 0.22 * capillary);
}

// Fraction of the scope's light reaching `world` past the instruments.
fn lit_fraction(world: vec3<f32>) -> f32 {
    if globals.params.w < 0.5 {
        return 1.0;
    }
    let c = globals.light_view_proj * vec4<f32>(world, 1.0);
    if c.w <= 0.0 {
        return 1.0;
    }
    let ndc = c.xyz / c.w;
    let uv = vec2<f32>(0.5 * ndc.x + 0.5, 0.5 - 0.5 * ndc.y);
    if uv.x < 0.0 || uv.x > 1.0 || uv.y < 0.0 || uv.y > 1.0 || ndc.z > 1.0 {
        return 1.0;
    }
    let texel = 1.0 / f32(textureDimensions(shadow_map).x);
    var sum = 0.0;
    for (var i = -1; i <= 1; i++) {
        for (var j = -1; j <= 1; j++) {
            let o = vec2<f32>(f32(i), f32(j)) * (1.5 * texel);
            sum += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + o, ndc.z - 1e-5);
        }
    }
    return sum / 9.0;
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
    // The beam's cone, and an inverse-square fall-off softened so the whole
    // organ stays visible.
    let cone = smoothstep(globals.light_dir.w, globals.params.z, dot(-l, globals.light_dir.xyz));
    var falloff = cone * globals.params.y / (1.0 + (dist / 120.0) * (dist / 120.0));
    let ndl = max(dot(n, l), 0.0);
    let ndh = max(dot(n, h), 0.0);
    let ndv = max(dot(n, view), 0.0);
    var base = in.color.rgb;
    var colour: vec3<f32>;
    if kind < 0.5 {
        falloff *= lit_fraction(in.world);
        if in.material.w > 0.5 {
            base = tissue_albedo(base, in.surface);
        }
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
        falloff *= lit_fraction(in.world);
        let diffuse = base * ndl;
        let spec = vec3<f32>(0.15) * pow(ndh, 32.0);
        colour = (diffuse + spec) * falloff + base * 0.02;
    }
    return vec4<f32>(colour, 1.0);
}
