//! End-to-end tests of the renderer on small synthetic scenes with hand-computed answers.

use crate::*;
use proptest::prelude::*;

const H: f64 = 0.75;
const GREY: [u8; 3] = [200, 200, 200];

/// D435i focal length on a `w × h` crop around the principal point (same f, so the same pixel
/// footprint as the 640 × 480 image, fewer rays).
fn crop(w: u32, h: u32) -> Intrinsics {
    Intrinsics {
        width: w,
        height: h,
        cx: w as f64 / 2.0,
        cy: h as f64 / 2.0,
        ..d435i_640x480()
    }
}

/// D435i intrinsics scaled down by 4 (160 × 120, f = 153.75 px).
fn quarter() -> Intrinsics {
    Intrinsics {
        width: 160,
        height: 120,
        fx: 153.75,
        fy: 153.75,
        cx: 80.0,
        cy: 60.0,
    }
}

fn table() -> SceneObject {
    SceneObject::table_top("table", [0.0, 0.0], [4.0, 4.0], H, GREY)
}

/// A camera `dist` m above (x, y, H) looking straight down, image top towards +x.
fn top_down(k: Intrinsics, x: f64, y: f64, dist: f64) -> Camera {
    Camera {
        intrinsics: k,
        pose: look_at([x, y, H + dist], [x, y, H], [1.0, 0.0, 0.0]).unwrap(),
    }
}

fn std_dev(mm: &[u16], mean: f64) -> f64 {
    let n = mm.len() as f64;
    (mm.iter().map(|&d| (d as f64 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

#[test]
fn table_seen_from_1m_is_1000mm_everywhere() {
    let scene = Scene::new(vec![table()]);
    let cam = top_down(quarter(), 0.0, 0.0, 1.0);
    let r = render(&scene, &cam, &DepthNoise::none(), 0).unwrap();
    assert_eq!(r.labels.len(), 160 * 120);
    assert!(r.labels.iter().all(|&l| l == 1));
    // z-depth, not ray length: the corner ray is √(1 + (79.5/153.75)² + (59.5/153.75)²) = 1.19 m
    // long, yet its optical z is 1.000 m like every other pixel.
    assert!(
        r.depth.mm.iter().all(|&d| d == 1000),
        "{:?}",
        &r.depth.mm[..4]
    );
    // Shade of an upward face: n · l = 1/√((−0.3)² + 0.2² + 1) = 0.94072; 0.35 + 0.65 · 0.94072 =
    // 0.96147; 200 · 0.96147 = 192.3 → 192.
    assert!(
        r.rgb.data.iter().all(|&c| c == [192, 192, 192]),
        "{:?}",
        r.rgb.data[0]
    );
}

#[test]
fn cube_of_5cm_at_1m_covers_its_projected_area() {
    // Top face at 1.0 m: side 0.05 · 615 / 1.0 = 30.75 px, area 30.75² = 945.6 px. Pixel centres
    // u + ½ inside [32 − 15.375, 32 + 15.375] = [16.625, 47.375] are u = 17..=46, 30 per axis,
    // so exactly 30² = 900 pixels; any placement gives between (30.75 − 1)² = 885 and
    // (30.75 + 1)² = 1008. The camera is straight above the cube's centre, so no side is seen.
    let scene = Scene::new(vec![
        table(),
        SceneObject::cube("cube", 0.05, [0.0, 0.0, H], [20, 60, 220]),
    ]);
    let cam = top_down(crop(64, 64), 0.0, 0.0, 1.05);
    let r = render(&scene, &cam, &DepthNoise::none(), 0).unwrap();
    let n = r.pixel_count(1);
    assert_eq!(n, 900);
    assert!((885..=1008).contains(&n));
    for (i, &l) in r.labels.iter().enumerate() {
        let expected = if l == 2 { 1000 } else { 1050 };
        assert_eq!(r.depth.mm[i], expected, "pixel {i}");
    }
    // The same cube in the full 640 × 480 D435i image: the square is [304.625, 335.375] ×
    // [224.625, 255.375], 30 × 30 pixel centres again.
    let full = top_down(d435i_640x480(), 0.0, 0.0, 1.05);
    let r = render(&scene, &full, &DepthNoise::none(), 0).unwrap();
    assert_eq!(r.pixel_count(1), 900);
    let m = r.mask(1);
    assert!(m.get(305, 225) && m.get(334, 254) && !m.get(304, 240) && !m.get(335, 240));
}

#[test]
fn centroid_of_a_cube_seen_from_above_is_its_top_face_centre() {
    let (x, y, s) = (0.1, -0.05, 0.05);
    let scene = Scene::new(vec![table(), SceneObject::cube("cube", s, [x, y, H], GREY)]);
    let c = visible_centroids(&scene, &top_down(crop(64, 64), x, y, 1.0)).unwrap();
    let top = c[1].unwrap();
    // The 900 top-face samples are symmetric about the face centre (x, y, H + s).
    assert!(
        (top[0] - x).abs() < 1e-6 && (top[1] - y).abs() < 1e-6,
        "{top:?}"
    );
    assert!((top[2] - (H + s)).abs() < 1e-6, "{top:?}");
    // The table's visible points all lie on its top face.
    assert!((c[0].unwrap()[2] - H).abs() < 1e-6);
    // From a camera 0.3 m to the −x side the cube's −x face shows: the centroid drops below the
    // top face and moves towards the camera.
    let side = Camera {
        intrinsics: crop(64, 64),
        pose: look_at([x - 0.3, y, H + 1.0], [x, y, H], [1.0, 0.0, 0.0]).unwrap(),
    };
    let c = visible_centroids(&scene, &side).unwrap()[1].unwrap();
    assert!(c[2] < H + s - 1e-3 && c[2] > H, "{c:?}");
    assert!(c[0] < x, "{c:?}");
    // An object out of view has no centroid.
    let far = Scene::new(vec![
        table(),
        SceneObject::cube("far", s, [3.0, 0.0, H], GREY),
    ]);
    assert_eq!(
        visible_centroids(&far, &top_down(crop(32, 32), 0.0, 0.0, 1.0)).unwrap()[1],
        None
    );
}

/// The area-weighted surface centroid of a cube seen from 60° elevation on its −x side is the
/// mean of its two visible faces (top and −x, equal areas s²):
/// (x − s/4, y, H + 3s/4), whatever the slant; the per-pixel mean leans to the top face, which
/// faces the camera more squarely (cos 30° vs cos 60° of image area per unit of surface).
#[test]
fn surface_centroid_weights_faces_by_area_not_by_image_area() {
    let (x, y, s) = (0.1, -0.05, 0.05);
    let scene = Scene::new(vec![table(), SceneObject::cube("cube", s, [x, y, H], GREY)]);
    let e = 60f64.to_radians();
    let target = [x, y, H + 0.75 * s];
    let eye = [x - e.cos(), y, target[2] + e.sin()];
    let cam = Camera {
        intrinsics: d435i_640x480(),
        pose: look_at(eye, target, [0.0, 0.0, 1.0]).unwrap(),
    };
    let area = surface_centroids(&scene, &cam).unwrap()[1].unwrap();
    let want = [x - s / 4.0, y, H + 0.75 * s];
    for a in 0..3 {
        // 1 mm: the faces are about 30 px across, so their outlines are sampled to ±½ px.
        assert!((area[a] - want[a]).abs() < 1e-3, "{area:?} vs {want:?}");
    }
    // Per pixel: top weighted cos 30°, side cos 60° → x = x − (s/2)·0.5/(0.5 + 0.866).
    let px = visible_centroids(&scene, &cam).unwrap()[1].unwrap();
    let wx = x - 0.5 * s * 0.5 / (0.5 + 0.75f64.sqrt());
    assert!((px[0] - wx).abs() < 1e-3, "{px:?}: x {wx}");
    assert!(
        px[2] > area[2] + 2e-3,
        "the pixel mean sits higher: {px:?} vs {area:?}"
    );
}

fn tabletop() -> Scene {
    Scene::new(vec![
        SceneObject::table_top("table", [0.1, 0.0], [0.8, 1.0], H, GREY),
        SceneObject::cube("cube", 0.05, [0.0, 0.1, H], [230, 200, 20]),
        SceneObject::upright_can("can", 0.06, 0.16, [0.05, -0.12, H], [200, 30, 30]),
        SceneObject::sphere("orange", 0.04, [-0.12, 0.0, H], [250, 140, 0]),
        SceneObject::drill("drill", [0.15, 0.05, H], 0.5, [40, 40, 40]),
    ])
}

#[test]
fn labels_mark_the_objects_and_agree_with_depth() {
    let scene = tabletop();
    let cam = Camera {
        intrinsics: quarter(),
        pose: look_at([-0.5, 0.0, H + 0.6], [0.0, 0.0, H], [0.0, 0.0, 1.0]).unwrap(),
    };
    let r = render(&scene, &cam, &DepthNoise::none(), 0).unwrap();
    // The top centre of each object (cube top, can lid, orange's top, drill body top) is visible
    // from this camera: its pixel carries that object's label.
    let tops = [
        [0.0, 0.1, H + 0.05],
        [0.05, -0.12, H + 0.16],
        [-0.12, 0.0, H + 0.08],
    ];
    for (k, p) in tops.iter().enumerate() {
        let [u, v] = cam.project(*p).unwrap();
        let i = v as usize * 160 + u as usize;
        assert_eq!(r.labels[i], k as u16 + 2, "object {k} at ({u:.1}, {v:.1})");
    }
    assert!(
        r.pixel_count(4) > 100,
        "the drill shows: {}",
        r.pixel_count(4)
    );
    // No noise, everything within range: a reading exactly where something is hit.
    for (l, d) in r.labels.iter().zip(&r.depth.mm) {
        assert_eq!(*l == 0, *d == 0);
    }
    let total: usize = (0..5).map(|i| r.pixel_count(i)).sum();
    assert_eq!(total, r.labels.iter().filter(|&&l| l != 0).count());
    assert!(
        r.labels.contains(&0),
        "the far edge of the table shows the background"
    );
    assert!(r
        .rgb
        .data
        .iter()
        .zip(&r.labels)
        .all(|(c, &l)| l != 0 || *c == DEFAULT_BACKGROUND));
}

#[test]
fn noise_grows_with_the_square_of_depth() {
    // σ₁ = 5 mm keeps the mm quantisation (variance 1/12 mm²) negligible: expected standard
    // deviations √(5² + 1/12) = 5.008 mm at 1 m and √(20² + 1/12) = 20.002 mm at 2 m, ratio 3.994.
    // With 19 200 pixels the relative standard error of a standard deviation is 1/√(2 · 19200) =
    // 0.5 %; the tolerances are 3 % (each) and 4 % (ratio).
    let noise = DepthNoise {
        sigma_at_1m: 0.005,
        ..DepthNoise::d435i()
    };
    let scene = Scene::new(vec![table()]);
    let at = |dist: f64| {
        render(&scene, &top_down(quarter(), 0.0, 0.0, dist), &noise, 11)
            .unwrap()
            .depth
            .mm
    };
    let (d1, d2) = (at(1.0), at(2.0));
    assert!(d1.iter().chain(&d2).all(|&d| d > 0), "no edges, no dropout");
    let mean1 = d1.iter().map(|&d| d as f64).sum::<f64>() / d1.len() as f64;
    // Standard error of the mean: 5 / √19200 = 0.036 mm.
    assert!((mean1 - 1000.0).abs() < 0.15, "{mean1}");
    let (s1, s2) = (std_dev(&d1, 1000.0), std_dev(&d2, 2000.0));
    assert!((s1 / 5.008 - 1.0).abs() < 0.03, "{s1}");
    assert!((s2 / 20.002 - 1.0).abs() < 0.03, "{s2}");
    assert!((s2 / s1 / 3.994 - 1.0).abs() < 0.04, "{}", s2 / s1);
    // The D435i preset: σ(1 m) = 1 mm, measured after quantisation √(1 + 1/12) = 1.041 mm.
    let d = render(
        &scene,
        &top_down(quarter(), 0.0, 0.0, 1.0),
        &DepthNoise::d435i(),
        3,
    )
    .unwrap();
    let s = std_dev(&d.depth.mm, 1000.0);
    assert!((s / 1.041 - 1.0).abs() < 0.04, "{s}");
}

#[test]
fn the_seed_alone_decides_the_noise() {
    let scene = tabletop();
    let cam = top_down(quarter(), 0.0, 0.0, 0.8);
    let a = render(&scene, &cam, &DepthNoise::d435i(), 5).unwrap();
    let b = render(&scene, &cam, &DepthNoise::d435i(), 5).unwrap();
    assert_eq!(a, b);
    let c = render(&scene, &cam, &DepthNoise::d435i(), 6).unwrap();
    assert_eq!((&a.rgb, &a.labels), (&c.rgb, &c.labels));
    let differ = a
        .depth
        .mm
        .iter()
        .zip(&c.depth.mm)
        .filter(|(x, y)| x != y)
        .count();
    // σ(0.8 m) = 0.64 mm: most pixels round differently under another seed.
    assert!(differ > a.depth.mm.len() / 3, "{differ}");
}

#[test]
fn upright_can_seen_from_the_side_has_its_tangent_width() {
    // Can radius r = 0.06 m, axis 1.0 m in front of the camera. The silhouette's half-width is
    // f · tan(asin(r/D)) = 615 · 0.06 / √(1 − 0.06²) = 36.967 px, so the row through the centre
    // covers [64 − 36.967, 64 + 36.967] = [27.033, 100.967]: pixel centres u + ½ for u = 27..=100,
    // 74 pixels. The nearest surface point is D − r = 0.94 m away.
    let scene = Scene::new(vec![SceneObject::upright_can(
        "can",
        0.06,
        0.3,
        [1.0, 0.0, 0.0],
        GREY,
    )]);
    let cam = Camera {
        intrinsics: crop(128, 64),
        pose: look_at([0.0, 0.0, 0.15], [1.0, 0.0, 0.15], [0.0, 0.0, 1.0]).unwrap(),
    };
    let r = render(&scene, &cam, &DepthNoise::none(), 0).unwrap();
    let row = &r.labels[32 * 128..33 * 128];
    let covered: Vec<usize> = (0..128).filter(|&u| row[u] == 1).collect();
    assert_eq!(covered.len(), 74);
    assert_eq!((covered[0], covered[73]), (27, 100));
    assert_eq!(r.depth.mm[32 * 128 + 63], 940);
    assert_eq!(r.depth.mm[32 * 128 + 64], 940);
    // Left and right halves mirror each other.
    let c = visible_centroids(&scene, &cam).unwrap()[0].unwrap();
    assert!(c[1].abs() < 1e-6 && c[0] < 1.0 - 0.03, "{c:?}");
}

#[test]
fn edge_dropout_empties_the_far_side_of_silhouettes() {
    let scene = Scene::new(vec![
        table(),
        SceneObject::cube("cube", 0.05, [0.0, 0.0, H], GREY),
    ]);
    let cam = top_down(crop(64, 64), 0.0, 0.0, 1.05);
    let all = DepthNoise {
        sigma_at_1m: 0.0,
        dropout_edge: 1.0,
        edge_width: 2,
        ..DepthNoise::d435i()
    };
    let r = render(&scene, &cam, &all, 1).unwrap();
    let cube = r.mask(1);
    // Expected: table pixels within Chebyshev distance 2 of a cube pixel (cube 17..=46 on both
    // axes, so the band is 15..=48 minus the cube: 34² − 30² = 256 pixels).
    for v in 0..64i64 {
        for u in 0..64i64 {
            let near_cube = (-2..=2).any(|dv| (-2..=2).any(|du| cube.get(u + du, v + dv)));
            let i = (v * 64 + u) as usize;
            let expected_zero = !cube.get(u, v) && near_cube;
            assert_eq!(r.depth.mm[i] == 0, expected_zero, "({u}, {v})");
        }
    }
    assert_eq!(r.depth.mm.iter().filter(|&&d| d == 0).count(), 256);
    let none = DepthNoise {
        dropout_edge: 0.0,
        ..all.clone()
    };
    assert!(render(&scene, &cam, &none, 1)
        .unwrap()
        .depth
        .mm
        .iter()
        .all(|&d| d > 0));
    // Half the band goes with p = 0.5 (binomial, n = 256: 128 ± 8; allow 4 σ).
    let half = DepthNoise {
        dropout_edge: 0.5,
        ..all
    };
    let z = render(&scene, &cam, &half, 1)
        .unwrap()
        .depth
        .mm
        .iter()
        .filter(|&&d| d == 0)
        .count();
    assert!((96..=160).contains(&z), "{z}");
}

#[test]
fn depth_beyond_max_range_is_missing_but_labelled() {
    let scene = Scene::new(vec![table()]);
    let noise = DepthNoise {
        max_range: 1.5,
        ..DepthNoise::none()
    };
    let r = render(&scene, &top_down(crop(16, 16), 0.0, 0.0, 2.0), &noise, 0).unwrap();
    assert!(r.depth.mm.iter().all(|&d| d == 0));
    assert!(r.labels.iter().all(|&l| l == 1));
}

#[test]
fn shadows_darken_the_table_beside_a_cube() {
    // Light direction l ∝ (−0.3, 0.2, 1). The table point (0.03, 0, H), 5 mm beyond the cube's +x
    // face, looks towards the light through that face: x falls to 0.025 after Δz = 0.005/0.3 =
    // 0.017 m < 0.05 m (the cube's height). Shade: k_a = 0.35 → 200 · 0.35 = 70 in shadow.
    let mut scene = Scene::new(vec![
        table(),
        SceneObject::cube("cube", 0.05, [0.0, 0.0, H], GREY),
    ]);
    let cam = top_down(crop(96, 96), 0.0, 0.0, 1.0);
    let [u, v] = cam.project([0.03, 0.0, H]).unwrap();
    let i = v as usize * 96 + u as usize;
    let lit = render(&scene, &cam, &DepthNoise::none(), 0).unwrap();
    assert_eq!(lit.rgb.data[i], [192; 3]);
    scene.lighting.cast_shadows = true;
    let shadowed = render(&scene, &cam, &DepthNoise::none(), 0).unwrap();
    assert_eq!(shadowed.rgb.data[i], [70; 3]);
    // The opposite side (−x) stays lit, the cube's top stays lit.
    let [u, v] = cam.project([-0.03, 0.0, H]).unwrap();
    assert_eq!(shadowed.rgb.data[v as usize * 96 + u as usize], [192; 3]);
    assert_eq!(shadowed.rgb.data[48 * 96 + 48], [192; 3]);
    assert_eq!(shadowed.depth, lit.depth);
}

#[test]
fn bad_inputs_are_errors_and_empty_images_are_fine() {
    let scene = Scene::new(vec![table()]);
    let cam = top_down(crop(8, 8), 0.0, 0.0, 1.0);
    let mut bad_cam = cam.clone();
    bad_cam.intrinsics.fy = -1.0;
    assert!(matches!(
        render(&scene, &bad_cam, &DepthNoise::none(), 0),
        Err(RenderError::Camera(_))
    ));
    for (cx, fx) in [(1e300, 615.0), (4.0, 1e-300), (f64::NAN, 615.0)] {
        let mut k = cam.clone();
        (k.intrinsics.cx, k.intrinsics.fx) = (cx, fx);
        assert!(
            render(&scene, &k, &DepthNoise::none(), 0).is_err(),
            "cx {cx}, fx {fx}"
        );
    }
    let far_away = Scene::new(vec![SceneObject::cube(
        "far",
        0.05,
        [1e300, 0.0, 0.0],
        GREY,
    )]);
    assert!(render(&far_away, &cam, &DepthNoise::none(), 0).is_err());
    let bad_noise = DepthNoise {
        sigma_at_1m: -1.0,
        ..DepthNoise::none()
    };
    match render(&scene, &cam, &bad_noise, 0) {
        Err(RenderError::Noise(e)) => assert_eq!(e.key, "sigma_at_1m"),
        other => panic!("{other:?}"),
    }
    let bad_scene = Scene::new(vec![SceneObject::sphere("ghost", 0.0, [0.0; 3], GREY)]);
    let e = visible_centroids(&bad_scene, &cam).unwrap_err();
    assert!(e.to_string().contains("ghost"), "{e}");
    let mut empty = cam.clone();
    empty.intrinsics.width = 0;
    let r = render(&scene, &empty, &DepthNoise::d435i(), 0).unwrap();
    assert!(r.labels.is_empty() && r.depth.mm.is_empty() && r.rgb.data.is_empty());
    // A camera inside a shape sees it at depth 0: no reading, but labelled.
    let inside = Scene::new(vec![SceneObject::sphere(
        "room",
        5.0,
        [0.0, 0.0, -4.0],
        GREY,
    )]);
    let r = render(&inside, &cam, &DepthNoise::none(), 0).unwrap();
    assert!(r.depth.mm.iter().all(|&d| d == 0) && r.labels.iter().all(|&l| l == 1));
    // An empty scene is all background.
    let r = render(&Scene::new(vec![]), &cam, &DepthNoise::d435i(), 0).unwrap();
    assert!(r.labels.iter().all(|&l| l == 0) && r.depth.mm.iter().all(|&d| d == 0));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Wherever a cube stands in view, its visible centroid projects into its labelled pixels'
    /// bounding box and lies inside the cube.
    #[test]
    fn centroid_projects_into_the_object(x in -0.12f64..0.12, y in -0.12f64..0.12, yaw in 0.0f64..1.6) {
        let s = 0.05;
        let scene = Scene::new(vec![table(), SceneObject::cube("cube", s, [x, y, H], GREY).yawed(yaw)]);
        let cam = Camera {
            intrinsics: quarter(),
            pose: look_at([-0.4, 0.1, H + 0.7], [0.0, 0.0, H], [0.0, 0.0, 1.0]).unwrap(),
        };
        let r = render(&scene, &cam, &DepthNoise::none(), 0).unwrap();
        let c = visible_centroids(&scene, &cam).unwrap()[1].unwrap();
        let local = scene.objects[1].pose.inverse() * nalgebra::Point3::from(c);
        prop_assert!(local.iter().all(|v| v.abs() <= s / 2.0 + 1e-6), "{local:?}");
        let [u, v] = cam.project(c).unwrap();
        let m = r.mask(1);
        let px: Vec<(u32, u32)> = (0..m.data.len()).filter(|&i| m.data[i]).map(|i| ((i % 160) as u32, (i / 160) as u32)).collect();
        prop_assert!(!px.is_empty());
        let (u0, u1) = (px.iter().map(|p| p.0).min().unwrap(), px.iter().map(|p| p.0).max().unwrap());
        let (v0, v1) = (px.iter().map(|p| p.1).min().unwrap(), px.iter().map(|p| p.1).max().unwrap());
        prop_assert!(u >= u0 as f64 && u <= u1 as f64 + 1.0 && v >= v0 as f64 && v <= v1 as f64 + 1.0);
    }
}

/// 64-bit FNV-1a of the depth image's bytes (little-endian u16s).
fn depth_hash(r: &Rendered) -> u64 {
    r.depth
        .mm
        .iter()
        .flat_map(|d| d.to_le_bytes())
        .fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
        })
}

#[test]
fn d435i_and_none_renders_are_unchanged() {
    // The hashes were printed by this test on the renderer as it stood before the sensor faults
    // were added (commit 78443e2, `DepthNoise` with five keys); the presets must keep giving
    // exactly those depth images, draw for draw.
    let scene = tabletop();
    let side = Camera {
        intrinsics: quarter(),
        pose: look_at([-0.5, 0.0, H + 0.6], [0.0, 0.0, H], [0.0, 0.0, 1.0]).unwrap(),
    };
    let above = top_down(quarter(), 0.0, 0.0, 0.8);
    let got = [
        depth_hash(&render(&scene, &side, &DepthNoise::d435i(), 5).unwrap()),
        depth_hash(&render(&scene, &above, &DepthNoise::d435i(), 6).unwrap()),
        depth_hash(&render(&scene, &side, &DepthNoise::none(), 0).unwrap()),
    ];
    assert_eq!(
        got,
        [
            0xf092_887a_fc92_a071,
            0x50bb_0255_cfbd_4e2e,
            0x0d2c_55e9_defb_7d3d
        ]
    );
}

/// The pixels (u, v) with no depth reading.
fn holes(r: &Rendered) -> Vec<(u32, u32)> {
    let w = r.depth.width as usize;
    (0..r.depth.mm.len())
        .filter(|&i| r.depth.mm[i] == 0)
        .map(|i| ((i % w) as u32, (i / w) as u32))
        .collect()
}

/// Sizes of the 4-connected groups of pixels without a reading.
fn hole_sizes(r: &Rendered) -> Vec<usize> {
    let (w, h) = (r.depth.width as usize, r.depth.height as usize);
    let mut seen = vec![false; w * h];
    let mut sizes = Vec::new();
    for start in 0..w * h {
        if seen[start] || r.depth.mm[start] != 0 {
            continue;
        }
        let (mut stack, mut n) = (vec![start], 0);
        seen[start] = true;
        while let Some(i) = stack.pop() {
            n += 1;
            let (u, v) = (i % w, i / w);
            let next = [
                (u > 0).then(|| i - 1),
                (u + 1 < w).then(|| i + 1),
                (v > 0).then(|| i - w),
                (v + 1 < h).then(|| i + w),
            ];
            for j in next.into_iter().flatten() {
                if !seen[j] && r.depth.mm[j] == 0 {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        sizes.push(n);
    }
    sizes
}

#[test]
fn random_dropouts_on_a_flat_plane_have_the_configured_fraction() {
    let scene = Scene::new(vec![table()]);
    let cam = top_down(quarter(), 0.0, 0.0, 1.0);
    // Isolated pixels, f = 1 % of 160 × 120 = 19 200 independent pixels: binomial mean 192,
    // σ = √(19 200 · 0.01 · 0.99) = 13.79, 4σ = 55.
    let isolated = DepthNoise {
        dropout_random: 0.01,
        dropout_blob: 1,
        ..DepthNoise::none()
    };
    let r = render(&scene, &cam, &isolated, 21).unwrap();
    let n = holes(&r).len();
    assert!((137..=247).contains(&n), "{n}");
    // Mostly single pixels: a hole has a missing 4-neighbour with probability ≈ 4 f = 0.04.
    let sizes = hole_sizes(&r);
    assert!(
        sizes.len() as f64 > 0.9 * n as f64,
        "{} groups",
        sizes.len()
    );
    // Labels and colour do not see the drop-outs.
    assert_eq!(
        r.labels,
        render(&scene, &cam, &DepthNoise::none(), 21)
            .unwrap()
            .labels
    );

    // Blobs of 1 × 1 to 3 × 3 at f = 5 % on a 320 × 240 crop, counted away from the top and left
    // borders (u, v ≥ 2, n = 318 · 238 = 75 684 pixels): mean 0.05 n = 3 784. Events are
    // Poisson-like with q = 0.0107 per pixel (N ≈ 810) and each removes s² pixels with
    // E[s⁴] = (1 + 16 + 81)/3 = 32.7, so σ ≤ √(810 · 32.7) = 163 and 4σ = 650.
    let blobs = DepthNoise {
        dropout_random: 0.05,
        dropout_blob: 3,
        ..DepthNoise::none()
    };
    let r = render(&scene, &top_down(crop(320, 240), 0.0, 0.0, 1.0), &blobs, 22).unwrap();
    let n = holes(&r).iter().filter(|&&(u, v)| u >= 2 && v >= 2).count();
    assert!((3_134..=4_434).contains(&n), "{n}");
    // Blobs: the mean group holds well over one pixel (E[s²] = 14/3 = 4.7 per event before
    // overlaps merge groups).
    let sizes = hole_sizes(&r);
    let mean = sizes.iter().sum::<usize>() as f64 / sizes.len() as f64;
    assert!(mean > 3.5, "{mean}");
    assert_eq!(sizes.iter().max().map(|&m| m >= 9), Some(true));

    // The realistic preset on a flat plane: only its drop-outs remove readings (no edge, so no
    // shadow, edge dropout or flying pixel), and every other pixel reads exactly what the D435i
    // preset reads: the faults draw from their own stream. f = 1 %, B = 3 over the 19 200
    // pixels: mean 192, σ ≤ √(19 200 · 0.00214 · 32.7) = 36.6, 4σ = 146.
    let real = render(&scene, &cam, &DepthNoise::realsense(), 23).unwrap();
    let d435i = render(&scene, &cam, &DepthNoise::d435i(), 23).unwrap();
    let n = holes(&real).len();
    assert!((46..=338).contains(&n), "{n}");
    assert!(d435i.depth.mm.iter().all(|&d| d > 0));
    for (a, b) in real.depth.mm.iter().zip(&d435i.depth.mm) {
        assert!(*a == 0 || a == b);
    }
}

#[test]
fn stereo_shadow_band_beside_a_box_has_its_geometric_width() {
    // A 0.1 × 0.1 × 0.2 m box on the table, camera 1 m above the table looking down at the box's
    // centre: top face at z_f = 0.8 m, table at z_b = 1.0 m, f = 615 px. Its top face spans
    // 615 · 0.05 / 0.8 = 38.4375 px either side of the centre 64: [25.5625, 102.4375] on both
    // axes. Seen from a second imager b = 0.05 m along optical +x, the top square's shadow on the
    // table shifts by b · h / (D − h) = 0.0125 m, i.e. f · b · (1/z_f − 1/z_b) = 30.75 · 0.25 =
    // 7.6875 px towards −u: the band is u ∈ [17.875, 25.5625], v ∈ [25.5625, 102.4375], so pixel
    // centres u + ½ give columns 18..=25 (8 px) on rows 26..=101, and nothing on the +u side.
    let scene = Scene::new(vec![
        table(),
        SceneObject::new(
            "box",
            Shape::cuboid([0.1, 0.1, 0.2]),
            Pose::translation(0.0, 0.0, H + 0.1),
            GREY,
        ),
    ]);
    let cam = top_down(crop(128, 128), 0.0, 0.0, 1.0);
    let band = |b: f64| DepthNoise {
        shadow_baseline: b,
        ..DepthNoise::none()
    };
    let rect = |us: std::ops::RangeInclusive<u32>| -> Vec<(u32, u32)> {
        (26..=101)
            .flat_map(|v| us.clone().map(move |u| (u, v)))
            .collect::<Vec<_>>()
    };
    let sorted = |mut p: Vec<(u32, u32)>| {
        p.sort_by_key(|&(u, v)| (v, u));
        p
    };
    let r = render(&scene, &cam, &band(0.05), 0).unwrap();
    assert_eq!(sorted(holes(&r)), sorted(rect(18..=25)));
    // The band is table seen by the colour camera.
    assert!(holes(&r)
        .iter()
        .all(|&(u, v)| r.labels[v as usize * 128 + u as usize] == 1));
    // The second imager on the other side: the band moves to [102.4375, 110.125], columns
    // 102..=109.
    let r = render(&scene, &cam, &band(-0.05), 0).unwrap();
    assert_eq!(sorted(holes(&r)), sorted(rect(102..=109)));
    // Twice the baseline, twice the width: 15.375 px, [10.1875, 25.5625], columns 10..=25.
    let r = render(&scene, &cam, &band(0.1), 0).unwrap();
    assert_eq!(sorted(holes(&r)), sorted(rect(10..=25)));
    // Readings outside the band are untouched.
    let exact = render(&scene, &cam, &DepthNoise::none(), 0).unwrap();
    for (a, b) in r.depth.mm.iter().zip(&exact.depth.mm) {
        assert!(*a == 0 || a == b);
    }
}

#[test]
fn flying_pixels_lie_between_the_two_depths_of_an_edge() {
    let scene = tabletop();
    let cam = Camera {
        intrinsics: quarter(),
        pose: look_at([-0.5, 0.0, H + 0.6], [0.0, 0.0, H], [0.0, 0.0, 1.0]).unwrap(),
    };
    let exact = render(&scene, &cam, &DepthNoise::none(), 0).unwrap();
    let (w, h) = (160usize, 120usize);
    // The 3 × 3 window's nearest and farthest exact readings (mm; 0 = nothing hit, skipped).
    let window = |i: usize| {
        let (u, v) = ((i % w) as i64, (i / w) as i64);
        let mut lo_hi = (u16::MAX, 0u16);
        for dv in -1..=1 {
            for du in -1..=1 {
                let (uu, vv) = (u + du, v + dv);
                if uu >= 0 && vv >= 0 && (uu as usize) < w && (vv as usize) < h {
                    let d = exact.depth.mm[vv as usize * w + uu as usize];
                    if d > 0 {
                        lo_hi = (lo_hi.0.min(d), lo_hi.1.max(d));
                    }
                }
            }
        }
        lo_hi
    };
    let flying = |p: f64| DepthNoise {
        flying_pixel: p,
        ..DepthNoise::none()
    };
    let all = render(&scene, &cam, &flying(1.0), 4).unwrap();
    let mut changed = 0;
    for i in 0..w * h {
        let (a, e) = (all.depth.mm[i], exact.depth.mm[i]);
        if a == e {
            continue;
        }
        changed += 1;
        // Only beside a discontinuity (a jump over edge_jump = 20 mm, less 1 mm of rounding), and
        // between its depths (± 1 mm of rounding).
        let (lo, hi) = window(i);
        assert!(e > 0 && hi - lo >= 19, "pixel {i}: {e} in [{lo}, {hi}]");
        assert!(
            a + 1 >= lo && a <= hi + 1,
            "pixel {i}: {a} outside [{lo}, {hi}]"
        );
    }
    // Pixels certainly beside an edge (a jump of at least 22 mm in their window): with p = 1
    // nearly all move (a weight w leaves the reading unchanged only when w · Δ < 0.5 mm, i.e.
    // with probability < 0.5/22 = 2.3 %).
    let edge: Vec<usize> = (0..w * h)
        .filter(|&i| {
            exact.depth.mm[i] > 0 && {
                let (lo, hi) = window(i);
                let e = exact.depth.mm[i];
                e - lo >= 22 || hi - e >= 22
            }
        })
        .collect();
    assert!(edge.len() > 300, "{}", edge.len());
    let moved = |r: &Rendered| {
        edge.iter()
            .filter(|&&i| r.depth.mm[i] != exact.depth.mm[i])
            .count()
    };
    assert!(
        moved(&all) as f64 > 0.95 * edge.len() as f64,
        "{}",
        moved(&all)
    );
    assert!(changed <= edge.len() + edge.len() / 4, "{changed}");
    // p = 0.3: a binomial share of them, 0.3 · (0.977..1) within 4 σ = 4 √(0.3 · 0.7 / n).
    let some = render(&scene, &cam, &flying(0.3), 4).unwrap();
    let share = moved(&some) as f64 / edge.len() as f64;
    let four_sigma = 4.0 * (0.21 / edge.len() as f64).sqrt();
    assert!(
        share > 0.3 * 0.977 - four_sigma && share < 0.3 + four_sigma,
        "{share}"
    );
    // Off: exactly the exact render.
    assert_eq!(render(&scene, &cam, &flying(0.0), 4).unwrap(), exact);
}

#[test]
fn the_seed_alone_decides_the_sensor_faults() {
    let scene = tabletop();
    let cam = Camera {
        intrinsics: quarter(),
        pose: look_at([-0.5, 0.0, H + 0.6], [0.0, 0.0, H], [0.0, 0.0, 1.0]).unwrap(),
    };
    let noise = DepthNoise::realsense();
    let a = render(&scene, &cam, &noise, 5).unwrap();
    assert_eq!(a, render(&scene, &cam, &noise, 5).unwrap());
    let c = render(&scene, &cam, &noise, 6).unwrap();
    assert_eq!((&a.rgb, &a.labels), (&c.rgb, &c.labels));
    assert_ne!(holes(&a), holes(&c));
    // Every fault shows: the preset has more holes than the D435i one on the same seed, and
    // a reading it keeps differs from the D435i's only at a flying pixel beside an edge.
    let d = render(&scene, &cam, &DepthNoise::d435i(), 5).unwrap();
    assert!(
        holes(&a).len() > holes(&d).len() + 100,
        "{} vs {}",
        holes(&a).len(),
        holes(&d).len()
    );
    let differ = (0..a.depth.mm.len())
        .filter(|&i| a.depth.mm[i] > 0 && d.depth.mm[i] > 0 && a.depth.mm[i] != d.depth.mm[i])
        .count();
    assert!(differ > 20 && differ < 2_000, "{differ}");
}
