// The laparoscope's lens, applied to the rendered scene (`render::lens`):
// the scene, drawn rectilinear at the internal resolution, is resampled
// into the window (bilinear: the upscale of a reduced render resolution),
// with radial barrel distortion and vignetting.
//
// Distortion: the radial term of Brown's lens model (Brown 1966, "Decentering
// distortion of lenses") with one coefficient k. A point shown at centred
// coordinate c (1 at the top and bottom edges' middles) comes from the
// rectilinear image at c (1 + k |c|^2) / (1 + k a^2), a the aspect ratio, so
// the left and right edges' middles stay put, the image bulges outwards (barrel)
// and the corners, which would come from beyond the rectilinear image, are
// black: the dark corners of a scope's image circle. Vignetting: the cos^4 law
// of natural illumination fall-off, cos^4 of the ray's angle off the axis,
// raised to the strength given.

struct Params {
    // x: distortion k, y: vignetting strength, z: aspect (width / height),
    // w: 1 for an exact copy (mask images)
    lens: vec4<f32>,
    // x: tan of half the vertical field of view
    field: vec4<f32>,
};

@group(0) @binding(0) var scene: texture_2d<f32>;
@group(0) @binding(1) var scene_sampler: sampler;
@group(0) @binding(2) var<uniform> params: Params;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

// One triangle covering the screen.
@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VertexOut {
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var out: VertexOut;
    out.clip = vec4<f32>(xy * 2.0 - 1.0, 0.0, 1.0);
    out.uv = vec2<f32>(xy.x, 1.0 - xy.y);
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    if params.lens.w > 0.5 {
        let size = vec2<f32>(textureDimensions(scene));
        let texel = vec2<i32>(clamp(in.uv * size, vec2<f32>(0.0), size - 1.0));
        return textureLoad(scene, texel, 0);
    }
    let k = params.lens.x;
    let aspect = params.lens.z;
    // Centred coordinates, 1 at the top and bottom edges' middles.
    let c = (in.uv - 0.5) * vec2<f32>(2.0 * aspect, 2.0);
    let r2 = dot(c, c);
    let source = c * (1.0 + k * r2) / (1.0 + k * aspect * aspect);
    let uv = source / vec2<f32>(2.0 * aspect, 2.0) + 0.5;
    if uv.x < 0.0 || uv.x > 1.0 || uv.y < 0.0 || uv.y > 1.0 {
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    var colour = textureSampleLevel(scene, scene_sampler, uv, 0.0).rgb;
    let t = length(source) * params.field.x;
    let cos2 = 1.0 / (1.0 + t * t);
    colour *= pow(cos2 * cos2, params.lens.y);
    return vec4<f32>(colour, 1.0);
}
