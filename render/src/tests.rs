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
    r.depth.mm.iter().flat_map(|d| d.to_le_bytes()).fold(
        0xcbf2_9ce4_8422_2325u64,
        |h, b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3),
    )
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
        [0xf092_887a_fc92_a071, 0x50bb_0255_cfbd_4e2e, 0x0d2c_55e9_defb_7d3d]
    );
}
