//! The laparoscopic view's look, drawn offscreen: instrument shadows from
//! the scope's light, the scope's lens (distortion, vignetting) and the
//! reduced internal resolution the window's frame budget uses.
//!
//! Needs a GPU adapter (see `tests/render.rs`: skipped without one unless
//! `KEYHOLE_REQUIRE_GPU=1`).
#![cfg(feature = "gui")]

use keyhole::render::offscreen::{render_default_scene, RenderRequest};
use keyhole::render::{Gpu, Lens, Shading};

fn gpu_available() -> bool {
    match Gpu::headless() {
        Ok(_) => true,
        Err(e) => {
            assert!(std::env::var("KEYHOLE_REQUIRE_GPU").as_deref() != Ok("1"), "KEYHOLE_REQUIRE_GPU=1 but: {e}");
            eprintln!("skipping: {e}");
            false
        }
    }
}

const W: u32 = 640;
const H: u32 = 360;

fn render(req: RenderRequest) -> image::RgbaImage {
    render_default_scene(&RenderRequest { width: W, height: H, ..req }).unwrap().image
}

fn luma(p: &image::Rgba<u8>) -> f64 {
    0.2126 * p.0[0] as f64 + 0.7152 * p.0[1] as f64 + 0.0722 * p.0[2] as f64
}

/// With the probe 12 mm above the capsule, shadows darken tissue and
/// cavity pixels and nothing else: never brighter anywhere, none on the
/// instruments themselves, and on the organ only close to the instruments
/// (the light sits 3.5 mm from the lens, so a shadow lies almost behind its
/// caster).
#[test]
fn instruments_cast_shadows_close_below_them_and_darken_nothing_else() {
    if !gpu_available() {
        return;
    }
    let base = RenderRequest { probe_depth: -12.0, lens: Lens::NONE, ..Default::default() };
    let shadowed = render(base.clone());
    let unshadowed = render(RenderRequest { shadows: false, ..base.clone() });
    let mask = render(RenderRequest { shading: Shading::Mask, ..base });
    let kind = |x: u32, y: u32| {
        let [r, g, b, _] = mask.get_pixel(x, y).0;
        if r > 128 && g < 64 && b < 64 {
            0
        } else if g > 128 && r < 64 {
            1
        } else if b > 128 {
            2
        } else {
            3
        }
    };
    let tools: Vec<(u32, u32)> =
        (0..H).flat_map(|y| (0..W).map(move |x| (x, y))).filter(|&(x, y)| kind(x, y) == 1).collect();
    assert!(!tools.is_empty());
    let (mut on_organ, mut on_cavity) = (0, 0);
    for y in 0..H {
        for x in 0..W {
            let (a, b) = (luma(shadowed.get_pixel(x, y)), luma(unshadowed.get_pixel(x, y)));
            assert!(a <= b + 1.0, "shadows brightened ({x}, {y}): {a} against {b}");
            if a < b - 4.0 {
                match kind(x, y) {
                    0 => {
                        on_organ += 1;
                        let near = tools.iter().any(|&(u, v)| (u as f64 - x as f64).hypot(v as f64 - y as f64) < 25.0);
                        assert!(near, "a shadow on the organ at ({x}, {y}) far from any instrument");
                    }
                    1 => panic!("an instrument is shadowed at ({x}, {y})"),
                    _ => on_cavity += 1,
                }
            }
        }
    }
    eprintln!("shadowed pixels: {on_organ} on the organ, {on_cavity} on the cavity");
    assert!(on_organ > 20, "no shadow on the organ ({on_organ} pixels)");
    assert!(on_cavity > 200, "no shadow on the cavity wall ({on_cavity} pixels)");
}

/// The 10 mm scope's lens: the centre as rendered, the corners black
/// (outside the image circle), the side edges darker than without the lens
/// (vignetting), and a rendering at half the internal resolution, scaled
/// up, close to the full one.
#[test]
fn the_scope_lens_blacks_the_corners_vignettes_the_edges_and_upscales() {
    if !gpu_available() {
        return;
    }
    let plain = render(RenderRequest { lens: Lens::NONE, ..Default::default() });
    let scope = render(RenderRequest { lens: Lens::SCOPE_10MM, ..Default::default() });
    for (x, y) in [(0, 0), (W - 1, 0), (0, H - 1), (W - 1, H - 1), (3, 3)] {
        assert_eq!(&scope.get_pixel(x, y).0[..3], &[0, 0, 0], "corner ({x}, {y})");
        assert!(luma(plain.get_pixel(x, y)) > 0.0 || (x, y) == (3, 3));
    }
    let centre = |img: &image::RgbaImage| {
        let mut s = 0.0;
        for y in H / 2 - 4..H / 2 + 4 {
            for x in W / 2 - 4..W / 2 + 4 {
                s += luma(img.get_pixel(x, y));
            }
        }
        s / 64.0
    };
    assert!((centre(&scope) - centre(&plain)).abs() < 2.0, "{} {}", centre(&scope), centre(&plain));
    let band = |img: &image::RgbaImage| {
        (H / 3..2 * H / 3).map(|y| (2..12).map(|x| luma(img.get_pixel(x, y))).sum::<f64>()).sum::<f64>()
    };
    assert!(band(&scope) < 0.9 * band(&plain), "{} {}", band(&scope), band(&plain));
    let half = render(RenderRequest { lens: Lens::NONE, render_scale: 0.5, ..Default::default() });
    let d: f64 =
        plain.pixels().zip(half.pixels()).map(|(a, b)| (luma(a) - luma(b)).abs()).sum::<f64>() / (W * H) as f64;
    eprintln!(
        "corners black; edge band {:.0} against {:.0}; half resolution differs by {d:.2}",
        band(&scope),
        band(&plain)
    );
    assert!(d < 6.0 && d > 0.0, "half resolution differs by {d} grey levels on average");
}
