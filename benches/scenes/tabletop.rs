//! Varied seeded tabletop scenes for the 3D perception stages' benchmark (`benches/perceive.rs`)
//! and tests (`tests/it/pose_stability.rs`, which includes this file by path): 3–8 boxes, cubes,
//! cans and spheres on a table, some pairs 1–2 cm apart, seen by the D435i-like 640×480 camera
//! from 0.5–1.2 m at 40–75° elevation.
//!
//! A small stand-in for the scene generator (`guider perception-bench`), written so the
//! 3D stages could be developed on scenes they were not tuned on; seeded by a SplitMix64, so a
//! seed always gives the same scene.

#![allow(dead_code)]

use guider_render::{d435i_640x480, look_at, Camera, Scene, SceneObject, Shape};

/// Height of the table top (m).
pub const TABLE_Z: f64 = 0.72;

/// SplitMix64: a seeded stream of uniform numbers.
pub struct Rng(u64);

impl Rng {
    /// The stream of `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// Uniform integer in [lo, hi].
    pub fn int(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next_u64() % (hi - lo + 1) as u64) as usize
    }
}

/// A rendered-scene recipe: the scene, its camera, and each object's footprint radius (m).
pub struct Tabletop {
    /// The scene (object 0 is the table).
    pub scene: Scene,
    /// The camera.
    pub camera: Camera,
}

/// One object of a random kind, its bottom centre at `base`, and the radius of its footprint's
/// bounding circle.
fn random_object(rng: &mut Rng, i: usize, base: [f64; 3]) -> (SceneObject, f64) {
    let colour = [
        rng.int(30, 230) as u8,
        rng.int(30, 230) as u8,
        rng.int(30, 230) as u8,
    ];
    match rng.int(0, 3) {
        0 => {
            let s = rng.range(0.04, 0.08);
            let o =
                SceneObject::cube(format!("cube_{i}"), s, base, colour).yawed(rng.range(0.0, 1.6));
            (o, s * std::f64::consts::FRAC_1_SQRT_2)
        }
        1 => {
            let (a, b, h) = (
                rng.range(0.04, 0.12),
                rng.range(0.03, 0.07),
                rng.range(0.03, 0.15),
            );
            let mut o = SceneObject::new(
                format!("box_{i}"),
                Shape::cuboid([a, b, h]),
                guider_core::vision::Pose::translation(base[0], base[1], base[2] + h / 2.0),
                colour,
            );
            o = o.yawed(rng.range(0.0, 3.1));
            (o, 0.5 * (a * a + b * b).sqrt())
        }
        2 => {
            let (r, h) = (rng.range(0.025, 0.05), rng.range(0.06, 0.16));
            (
                SceneObject::upright_can(format!("can_{i}"), r, h, base, colour),
                r,
            )
        }
        _ => {
            let r = rng.range(0.025, 0.045);
            (
                SceneObject::sphere(format!("sphere_{i}"), r, base, colour),
                r,
            )
        }
    }
}

/// Scene `seed`: a 1.4 m × 1.2 m table at [`TABLE_Z`] centred on (0.75, 0), 3–8 objects placed
/// without overlap within 0.2 m of the point the camera looks at, about one object in three
/// 1–2 cm from an earlier one (footprint circles), the others at least 3 cm apart; the camera
/// 0.5–1.2 m from that point at 40–75° elevation and an azimuth within ±60° of −x.
pub fn tabletop(seed: u64) -> Tabletop {
    let mut rng = Rng::new(seed);
    let target = [0.75 + rng.range(-0.1, 0.1), rng.range(-0.1, 0.1), TABLE_Z];
    let n = rng.int(3, 8);
    let mut objects = vec![SceneObject::table_top(
        "table",
        [0.75, 0.0],
        [1.4, 1.2],
        TABLE_Z,
        [150, 120, 90],
    )];
    let mut placed: Vec<([f64; 2], f64)> = Vec::new();
    let mut tries = 0;
    while placed.len() < n && tries < 2000 {
        tries += 1;
        let i = objects.len();
        let near = !placed.is_empty() && rng.int(0, 2) == 0;
        // Draw the kind and size first (at the origin), then place the footprint.
        let (proto, r) = random_object(&mut rng, i, [0.0, 0.0, TABLE_Z]);
        let xy = if near {
            let (c, rc) = placed[rng.int(0, placed.len() - 1)];
            let gap = rng.range(0.01, 0.02);
            let a = rng.range(0.0, std::f64::consts::TAU);
            [
                c[0] + (rc + r + gap) * a.cos(),
                c[1] + (rc + r + gap) * a.sin(),
            ]
        } else {
            [
                target[0] + rng.range(-0.2, 0.2),
                target[1] + rng.range(-0.2, 0.2),
            ]
        };
        let min_gap = if near { 0.0099 } else { 0.03 };
        let fits = placed.iter().all(|(c, rc)| {
            ((c[0] - xy[0]).powi(2) + (c[1] - xy[1]).powi(2)).sqrt() >= rc + r + min_gap
        });
        if !fits {
            continue;
        }
        let mut o = proto;
        o.pose.translation.vector.x += xy[0];
        o.pose.translation.vector.y += xy[1];
        placed.push((xy, r));
        objects.push(o);
    }
    let d = rng.range(0.5, 1.2);
    let el = rng.range(40.0f64, 75.0).to_radians();
    let az = rng.range(-60.0f64, 60.0).to_radians();
    let eye = [
        target[0] - d * el.cos() * az.cos(),
        target[1] - d * el.cos() * az.sin(),
        target[2] + d * el.sin(),
    ];
    let camera = Camera {
        intrinsics: d435i_640x480(),
        pose: look_at(eye, target, [0.0, 0.0, 1.0]).expect("camera above the table"),
    };
    Tabletop {
        scene: Scene::new(objects),
        camera,
    }
}

/// [`trio`] with a 6 cm cube and a 5 cm can 25 cm to either side, so that the trio is not the
/// whole scene (its cluster is then not the root of the hierarchy, which HDBSCAN never selects).
pub fn trio_in_company(gap: f64) -> Tabletop {
    let mut t = trio(gap);
    let z = TABLE_Z;
    t.scene.objects.push(SceneObject::cube(
        "cube",
        0.06,
        [0.72, -0.3, z],
        [200, 200, 200],
    ));
    t.scene.objects.push(SceneObject::upright_can(
        "can_2",
        0.025,
        0.12,
        [0.8, 0.3, z],
        [60, 160, 60],
    ));
    t
}

/// A sphere, an upright can and a box in a row, `gap` (m) apart (footprint to footprint), on the
/// table 0.8 m in front of a camera at 55° elevation.
pub fn trio(gap: f64) -> Tabletop {
    let z = TABLE_Z;
    let (rs, rc, bx) = (0.035, 0.035, 0.06);
    let y0 = -(rs + gap + 2.0 * rc + gap + bx / 2.0) / 2.0;
    let sphere_y = y0;
    let can_y = sphere_y + rs + gap + rc;
    let box_y = can_y + rc + gap + bx / 2.0;
    let x = 0.75;
    let objects = vec![
        SceneObject::table_top("table", [0.75, 0.0], [1.4, 1.2], z, [150, 120, 90]),
        SceneObject::sphere("sphere", rs, [x, sphere_y, z], [210, 60, 40]),
        SceneObject::upright_can("can", rc, 0.11, [x, can_y, z], [40, 60, 160]),
        SceneObject::new(
            "box",
            Shape::cuboid([bx, bx, 0.08]),
            guider_core::vision::Pose::translation(x, box_y, z + 0.04),
            [230, 200, 30],
        ),
    ];
    let (d, el) = (0.8f64, 55f64.to_radians());
    let eye = [x - d * el.cos(), 0.0, z + d * el.sin()];
    let camera = Camera {
        intrinsics: d435i_640x480(),
        pose: look_at(eye, [x, 0.0, z], [0.0, 0.0, 1.0]).expect("camera above the table"),
    };
    Tabletop {
        scene: Scene::new(objects),
        camera,
    }
}
