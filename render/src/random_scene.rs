//! Random tabletop scenes for the perception benchmark (issue 13, point 2): 3–8 objects of the
//! [catalogue](crate::catalogue) on a table, placed without overlap at random yaws (some pairs
//! 1–2 cm apart by design), seen by the D435i-like 640 × 480 camera ([`d435i_640x480`]) from a
//! random pose: 0.5–1.2 m from a point on the table, 40–75° above it, from any azimuth.
//!
//! # Drawing one scene ([`generate`])
//! Every draw comes from one `ChaCha8Rng::seed_from_u64(seed)`. An attempt draws, in order:
//! 1. the table: height, colour;
//! 2. the camera: the target point on the table (uniform within ±`target_offset` of the table's
//!    centre), distance d, elevation, azimuth (all uniform); the camera looks at the target with
//!    the world's z up;
//! 3. the object count n (uniform in [`objects_min`, `objects_max`]), then per object its class
//!    (uniform over [`CLASSES`]), its dimensions ([`ObjectClass::sample`]) and its colour (HSV
//!    uniform, redrawn while closer than 60 in RGB to the table's colour);
//! 4. the placement, object by object, up to `placement_tries` positions each: with probability
//!    `near_probability` (once some object stands) next to an earlier object at a footprint gap
//!    uniform in [`near_gap_min`, `near_gap_max`] along a random direction (bisection on the
//!    distance along it); otherwise uniform within ±0.35 d of the target. A position is kept when
//!    the footprint lies on the table (`table_margin` from its edges), keeps at least `min_gap`
//!    from every other footprint (at least `near_gap_min` from all for a near placement), and the
//!    object's extruded footprint (its footprint at the table and at its height) projects
//!    wholly inside the image, `image_margin` px from its border.
//!
//! When an object finds no position, the attempt is dropped and the next one draws everything
//! anew from the same stream (at most `max_attempts`), so a scene is a rejection sample: every
//! object stands wholly in view. Footprints bound the shapes, so disjoint footprints mean
//! disjoint objects.
//!
//! The depth noise is [`bench_noise`] and its seed the next draw of the stream.
//!
//! # Seeds
//! Scene i of a benchmark with seed S uses [`scene_seed`]`(S, i)`, a SplitMix64 mix of both, so
//! any scene can be regenerated alone.

use std::collections::BTreeMap;
use std::f64::consts::PI;

use guider_core::{ParamError, Range};
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::catalogue::{uniform, CatalogueObject, ObjectClass, PhysicalTruth, CLASSES};
use crate::footprint::{Footprint, P2};
use crate::{d435i_640x480, look_at, Camera, DepthNoise, RenderError, Scene, SceneObject};

/// The depth noise of the benchmark's scenes: the RealSense faults of [`DepthNoise::realsense`]
/// (random drop-outs, holes and flying pixels at depth edges, the stereo shadow, axial noise).
pub fn bench_noise() -> DepthNoise {
    DepthNoise::realsense()
}

/// Scene generator parameters (a config table; every length in m, angle in degrees).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneGenConfig {
    /// Fewest objects per scene; default 3; range [1, 32].
    pub objects_min: u32,
    /// Most objects per scene; default 8; range [objects_min, 32].
    pub objects_max: u32,
    /// Least camera distance to the target point (m); default 0.5; range (0.2, 5].
    pub distance_min: f64,
    /// Largest camera distance (m); default 1.2; range [distance_min, 5].
    pub distance_max: f64,
    /// Least elevation of the camera above the table plane, seen from the target (°); default
    /// 40; range (0, 89].
    pub elevation_min_deg: f64,
    /// Largest elevation (°); default 75; range [elevation_min_deg, 89].
    pub elevation_max_deg: f64,
    /// Probability that an object is placed next to an earlier one; default 0.3; range [0, 1].
    pub near_probability: f64,
    /// Least footprint gap of a near pair (m); default 0.01; range (0, 0.5].
    pub near_gap_min: f64,
    /// Largest footprint gap of a near pair (m); default 0.02; range [near_gap_min, 0.5].
    pub near_gap_max: f64,
    /// Least footprint gap of every other pair (m); default 0.03; range [near_gap_min, 1].
    pub min_gap: f64,
    /// Table size along x and y (m); default [1.2, 0.9]; each in [0.3, 5].
    pub table_size: [f64; 2],
    /// Least table height (m); default 0.70; range [0, 2].
    pub table_height_min: f64,
    /// Largest table height (m); default 0.80; range [table_height_min, 2].
    pub table_height_max: f64,
    /// Largest offset of the camera's target from the table's centre, per axis (m); default
    /// 0.1; range [0, 1].
    pub target_offset: f64,
    /// Least distance of a footprint from the table's edges (m); default 0.03; range [0, 1].
    pub table_margin: f64,
    /// Least distance of an object's projection from the image border (px); default 8; range
    /// [0, 100].
    pub image_margin: f64,
    /// Positions tried per object before the attempt is dropped; default 200; range [1, 10000].
    pub placement_tries: u32,
    /// Attempts before giving up; default 2000; range [1, 100000].
    pub max_attempts: u32,
}

impl Default for SceneGenConfig {
    fn default() -> Self {
        Self {
            objects_min: 3,
            objects_max: 8,
            distance_min: 0.5,
            distance_max: 1.2,
            elevation_min_deg: 40.0,
            elevation_max_deg: 75.0,
            near_probability: 0.3,
            near_gap_min: 0.01,
            near_gap_max: 0.02,
            min_gap: 0.03,
            table_size: [1.2, 0.9],
            table_height_min: 0.70,
            table_height_max: 0.80,
            target_offset: 0.1,
            table_margin: 0.03,
            image_margin: 8.0,
            placement_tries: 200,
            max_attempts: 2000,
        }
    }
}

impl SceneGenConfig {
    /// Checks every range (NaN fails); errors name the key.
    pub fn validate(&self) -> Result<(), ParamError> {
        let count = |key: &str, v: u32, lo: u32, hi: u32| {
            if (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(ParamError::new(
                    key,
                    format!("{v} is outside the valid range [{lo}, {hi}]"),
                ))
            }
        };
        count("objects_min", self.objects_min, 1, 32)?;
        count("objects_max", self.objects_max, self.objects_min, 32)?;
        Range::new(0.2, false, 5.0, true).check("distance_min", self.distance_min)?;
        Range::new(self.distance_min, true, 5.0, true).check("distance_max", self.distance_max)?;
        Range::new(0.0, false, 89.0, true).check("elevation_min_deg", self.elevation_min_deg)?;
        Range::new(self.elevation_min_deg, true, 89.0, true)
            .check("elevation_max_deg", self.elevation_max_deg)?;
        Range::UNIT.check("near_probability", self.near_probability)?;
        Range::new(0.0, false, 0.5, true).check("near_gap_min", self.near_gap_min)?;
        Range::new(self.near_gap_min, true, 0.5, true).check("near_gap_max", self.near_gap_max)?;
        Range::new(self.near_gap_min, true, 1.0, true).check("min_gap", self.min_gap)?;
        for (i, &s) in self.table_size.iter().enumerate() {
            Range::new(0.3, true, 5.0, true).check(&format!("table_size[{i}]"), s)?;
        }
        Range::new(0.0, true, 2.0, true).check("table_height_min", self.table_height_min)?;
        Range::new(self.table_height_min, true, 2.0, true)
            .check("table_height_max", self.table_height_max)?;
        Range::new(0.0, true, 1.0, true).check("target_offset", self.target_offset)?;
        Range::new(0.0, true, 1.0, true).check("table_margin", self.table_margin)?;
        Range::new(0.0, true, 100.0, true).check("image_margin", self.image_margin)?;
        count("placement_tries", self.placement_tries, 1, 10_000)?;
        count("max_attempts", self.max_attempts, 1, 100_000)
    }
}

/// One object of a generated scene and its truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectTruth {
    /// The renderer's label of the object (its index in `scene.objects` + 1).
    pub label: u16,
    /// Its name in the scene (`<class>_<k>`).
    pub name: String,
    /// Its class.
    pub class: ObjectClass,
    /// Its dimensions (m).
    pub dims: BTreeMap<String, f64>,
    /// Its frame's origin: the footprint centre on the table (world frame, m).
    pub position: [f64; 3],
    /// Its yaw about the vertical (rad).
    pub yaw: f64,
    /// Height above the table (m).
    pub height: f64,
    /// Its colour.
    pub colour: [u8; 3],
    /// The analytic truth of the feasibility checks.
    pub truth: PhysicalTruth,
    /// Its footprint in the world frame (not serialised).
    #[serde(skip)]
    pub footprint: Footprint,
}

/// A generated scene.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneratedScene {
    /// The seed it was generated from.
    pub seed: u64,
    /// The scene: the table first, then the objects.
    pub scene: Scene,
    /// The camera.
    pub camera: Camera,
    /// The depth noise to render with.
    pub noise: DepthNoise,
    /// The seed of the depth noise.
    pub noise_seed: u64,
    /// The objects (scene order).
    pub objects: Vec<ObjectTruth>,
    /// Near pairs placed by design (indices into `objects`, the earlier one first).
    pub near_pairs: Vec<(usize, usize)>,
    /// Height of the table top (m).
    pub table_z: f64,
    /// Attempts it took (1 = the first).
    pub attempts: u32,
}

/// The seed of scene `index` of a benchmark with seed `bench_seed`: SplitMix64 of
/// `bench_seed · φ64 + index` (φ64 = 0x9E37_79B9_7F4A_7C15).
pub fn scene_seed(bench_seed: u64, index: u64) -> u64 {
    let mut z = bench_seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(index)
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Why a scene could not be generated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GenError {
    /// A parameter is out of range.
    #[error("scene generator: {0}")]
    Config(ParamError),
    /// No attempt placed every object.
    #[error("scene generator: no layout found in {attempts} attempts (seed {seed}); allow more attempts or fewer objects")]
    NoLayout {
        /// The seed.
        seed: u64,
        /// Attempts made.
        attempts: u32,
    },
    /// The camera could not be built.
    #[error("scene generator: {0}")]
    Render(RenderError),
}

/// Draws one scene (see the module doc).
pub fn generate(seed: u64, cfg: &SceneGenConfig) -> Result<GeneratedScene, GenError> {
    cfg.validate().map_err(GenError::Config)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for attempt in 1..=cfg.max_attempts {
        if let Some(mut g) = attempt_scene(&mut rng, cfg)? {
            g.seed = seed;
            g.attempts = attempt;
            g.noise_seed = rng.next_u64();
            return Ok(g);
        }
    }
    Err(GenError::NoLayout {
        seed,
        attempts: cfg.max_attempts,
    })
}

/// RGB of an HSV colour (h in [0, 360), s, v in [0, 1]).
fn hsv(h: f64, s: f64, v: f64) -> [u8; 3] {
    let c = v * s;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|t| ((t + m) * 255.0).round().clamp(0.0, 255.0) as u8)
}

fn colour_distance(a: [u8; 3], b: [u8; 3]) -> f64 {
    a.iter()
        .zip(&b)
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// An object drawn but not yet placed.
struct Pending {
    obj: CatalogueObject,
    colour: [u8; 3],
}

/// A placed object.
struct Placed {
    centre: P2,
    yaw: f64,
    footprint: Footprint,
}

fn attempt_scene(
    rng: &mut ChaCha8Rng,
    cfg: &SceneGenConfig,
) -> Result<Option<GeneratedScene>, GenError> {
    // 1. Table.
    let table_z = uniform(rng, cfg.table_height_min, cfg.table_height_max);
    let wood = uniform(rng, 120.0, 190.0);
    let table_colour = [
        wood.round() as u8,
        (wood * uniform(rng, 0.75, 0.9)).round() as u8,
        (wood * uniform(rng, 0.55, 0.75)).round() as u8,
    ];
    let table_centre = [0.0, 0.0];
    // 2. Camera.
    let target = [
        table_centre[0] + uniform(rng, -cfg.target_offset, cfg.target_offset),
        table_centre[1] + uniform(rng, -cfg.target_offset, cfg.target_offset),
    ];
    let dist = uniform(rng, cfg.distance_min, cfg.distance_max);
    let elev = uniform(rng, cfg.elevation_min_deg, cfg.elevation_max_deg).to_radians();
    let az = uniform(rng, 0.0, 2.0 * PI);
    let eye = [
        target[0] + dist * elev.cos() * az.cos(),
        target[1] + dist * elev.cos() * az.sin(),
        table_z + dist * elev.sin(),
    ];
    let pose =
        look_at(eye, [target[0], target[1], table_z], [0.0, 0.0, 1.0]).map_err(GenError::Render)?;
    let camera = Camera {
        intrinsics: d435i_640x480(),
        pose,
    };
    // 3. Objects.
    let n =
        cfg.objects_min + (rng.next_u64() % (cfg.objects_max - cfg.objects_min + 1) as u64) as u32;
    let mut pending = Vec::new();
    for _ in 0..n {
        let class = CLASSES[(rng.next_u64() % CLASSES.len() as u64) as usize];
        let obj = class.sample(rng);
        let colour = loop {
            let c = hsv(
                uniform(rng, 0.0, 360.0),
                uniform(rng, 0.45, 0.9),
                uniform(rng, 0.45, 0.95),
            );
            if colour_distance(c, table_colour) >= 60.0 {
                break c;
            }
        };
        pending.push(Pending { obj, colour });
    }
    // 4. Placement.
    let half = [cfg.table_size[0] / 2.0, cfg.table_size[1] / 2.0];
    let on_table = |f: &Footprint| {
        f.vertices().all(|q| {
            (q[0] - table_centre[0]).abs() <= half[0] - cfg.table_margin
                && (q[1] - table_centre[1]).abs() <= half[1] - cfg.table_margin
        })
    };
    let k = camera.intrinsics;
    let in_view = |f: &Footprint, height: f64| {
        f.vertices().all(|q| {
            [table_z, table_z + height].iter().all(|&z| {
                camera.project([q[0], q[1], z]).is_some_and(|uv| {
                    uv[0] >= cfg.image_margin
                        && uv[0] <= k.width as f64 - cfg.image_margin
                        && uv[1] >= cfg.image_margin
                        && uv[1] <= k.height as f64 - cfg.image_margin
                })
            })
        })
    };
    let spread = 0.35 * dist;
    let mut placed: Vec<Placed> = Vec::new();
    let mut near_pairs = Vec::new();
    for (i, p) in pending.iter().enumerate() {
        let mut found = None;
        for _ in 0..cfg.placement_tries {
            let yaw = uniform(rng, 0.0, 2.0 * PI);
            let near = !placed.is_empty() && uniform(rng, 0.0, 1.0) < cfg.near_probability;
            let (centre, partner) = if near {
                let j = (rng.next_u64() % placed.len() as u64) as usize;
                let gap = uniform(rng, cfg.near_gap_min, cfg.near_gap_max);
                let phi = uniform(rng, 0.0, 2.0 * PI);
                match place_beside(&placed[j], &p.obj.footprint, yaw, phi, gap) {
                    Some(c) => (c, Some(j)),
                    None => continue,
                }
            } else {
                (
                    [
                        target[0] + uniform(rng, -spread, spread),
                        target[1] + uniform(rng, -spread, spread),
                    ],
                    None,
                )
            };
            let f = p.obj.footprint.transformed(centre, yaw);
            if !on_table(&f) {
                continue;
            }
            let apart = placed.iter().enumerate().all(|(j, q)| {
                let g = f.distance(&q.footprint);
                if Some(j) == partner {
                    g >= cfg.near_gap_min && g <= cfg.near_gap_max
                } else if partner.is_some() {
                    g >= cfg.near_gap_min
                } else {
                    g >= cfg.min_gap
                }
            });
            if !apart || !in_view(&f, p.obj.height) {
                continue;
            }
            found = Some((
                Placed {
                    centre,
                    yaw,
                    footprint: f,
                },
                partner,
            ));
            break;
        }
        let Some((pl, partner)) = found else {
            return Ok(None);
        };
        if let Some(j) = partner {
            near_pairs.push((j, i));
        }
        placed.push(pl);
    }
    let mut objects = vec![SceneObject::table_top(
        "table",
        table_centre,
        cfg.table_size,
        table_z,
        table_colour,
    )];
    let mut truths = Vec::new();
    for (i, (p, pl)) in pending.iter().zip(placed).enumerate() {
        let name = format!("{}_{}", p.obj.class.name(), i + 1);
        let base = [pl.centre[0], pl.centre[1], table_z];
        objects.push(p.obj.placed(name.clone(), base, pl.yaw, p.colour));
        truths.push(ObjectTruth {
            label: (i + 2) as u16,
            name,
            class: p.obj.class,
            dims: p.obj.dims.clone(),
            position: base,
            yaw: pl.yaw,
            height: p.obj.height,
            colour: p.colour,
            truth: p.obj.truth,
            footprint: pl.footprint,
        });
    }
    Ok(Some(GeneratedScene {
        seed: 0,
        scene: Scene::new(objects),
        camera,
        noise: bench_noise(),
        noise_seed: 0,
        objects: truths,
        near_pairs,
        table_z,
        attempts: 0,
    }))
}

/// The centre, along direction `phi` from `other`'s centre, at which `footprint` (turned by
/// `yaw`) keeps the gap `gap` from `other` (bisection on the distance, to 0.1 mm); `None` when
/// the gap cannot be met along that ray.
fn place_beside(other: &Placed, footprint: &Footprint, yaw: f64, phi: f64, gap: f64) -> Option<P2> {
    let dir = [phi.cos(), phi.sin()];
    let at = |t: f64| [other.centre[0] + t * dir[0], other.centre[1] + t * dir[1]];
    let gap_at = |t: f64| footprint.transformed(at(t), yaw).distance(&other.footprint);
    let _ = other.yaw;
    let (mut lo, mut hi) = (
        0.0,
        other.footprint.bounding_radius(other.centre)
            + footprint.bounding_radius([0.0, 0.0])
            + gap
            + 0.01,
    );
    if gap_at(hi) < gap {
        return None;
    }
    while hi - lo > 1e-4 {
        let mid = (lo + hi) / 2.0;
        if gap_at(mid) < gap {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(at(hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Shape;
    use nalgebra::Point3;

    /// Points of a shape's surface that bound its xy extent (box corners, cylinder rims,
    /// sphere equators), in the world frame.
    fn extreme_points(shape: &Shape, pose: &crate::Pose, out: &mut Vec<Point3<f64>>) {
        match shape {
            Shape::Box { half_extents: h } => {
                for sx in [-1.0, 1.0] {
                    for sy in [-1.0, 1.0] {
                        for sz in [-1.0, 1.0] {
                            out.push(pose * Point3::new(sx * h[0], sy * h[1], sz * h[2]));
                        }
                    }
                }
            }
            Shape::Cylinder {
                radius,
                half_height,
            } => {
                for k in 0..64 {
                    let a = 2.0 * PI * k as f64 / 64.0;
                    for z in [-half_height, *half_height] {
                        out.push(pose * Point3::new(radius * a.cos(), radius * a.sin(), z));
                    }
                }
            }
            Shape::Sphere { radius } => {
                for k in 0..64 {
                    let a = 2.0 * PI * k as f64 / 64.0;
                    out.push(pose * Point3::new(radius * a.cos(), radius * a.sin(), 0.0));
                }
            }
            Shape::Compound(parts) => {
                for p in parts {
                    extreme_points(&p.shape, &(pose * p.pose), out);
                }
            }
        }
    }

    /// Distance from p to the footprint (0 inside).
    fn outside_by(f: &Footprint, p: P2) -> f64 {
        if f.contains(p) {
            return 0.0;
        }
        f.pieces
            .iter()
            .flat_map(|poly| {
                (0..poly.len()).map(move |i| {
                    crate::footprint::point_segment_distance(p, poly[i], poly[(i + 1) % poly.len()])
                })
            })
            .fold(f64::MAX, f64::min)
    }

    #[test]
    fn objects_stand_apart_on_the_table_in_view_and_in_count() {
        let cfg = SceneGenConfig::default();
        let mut counts = BTreeMap::new();
        let mut near = 0;
        for i in 0..24 {
            let g = generate(scene_seed(11, i), &cfg).unwrap();
            let n = g.objects.len();
            *counts.entry(n).or_insert(0) += 1;
            assert!((3..=8).contains(&n), "{n}");
            assert_eq!(g.scene.objects.len(), n + 1);
            assert!(g.scene.validate().is_ok());
            near += g.near_pairs.len();
            // Camera: 0.5–1.2 m from a point of the table plane, 40–75° up.
            let eye = g.camera.pose.translation.vector;
            let fwd = g.camera.pose.rotation * nalgebra::Vector3::z();
            let t = (g.table_z - eye.z) / fwd.z;
            let target = eye + fwd * t;
            assert!((0.5..=1.2).contains(&t), "{t}");
            let elev = (eye.z - target.z)
                .atan2(((eye.x - target.x).powi(2) + (eye.y - target.y).powi(2)).sqrt());
            assert!(
                (40.0..=75.0).contains(&elev.to_degrees()),
                "{}",
                elev.to_degrees()
            );
            for (a, o) in g.objects.iter().enumerate() {
                let so = &g.scene.objects[o.label as usize - 1];
                assert_eq!(so.name, o.name);
                // On the table: resting at its height, footprint within the table top.
                assert!((so.pose.translation.z - g.table_z).abs() < 1e-12);
                for q in o.footprint.vertices() {
                    assert!(q[0].abs() <= 0.6 && q[1].abs() <= 0.45, "{q:?}");
                }
                // Every surface extreme lies in its own footprint (within the 256-gon's
                // 3 µm) and above the table, and in no other object's footprint.
                let mut pts = Vec::new();
                extreme_points(&so.shape, &so.pose, &mut pts);
                for p in &pts {
                    assert!(p.z >= g.table_z - 1e-9, "{} below the table", o.name);
                    assert!(
                        outside_by(&o.footprint, [p.x, p.y]) < 1e-5,
                        "{}: {p:?}",
                        o.name
                    );
                    for (b, other) in g.objects.iter().enumerate() {
                        if a != b {
                            assert!(outside_by(&other.footprint, [p.x, p.y]) > 0.009);
                        }
                    }
                }
                // In view.
                for p in &pts {
                    let uv = g.camera.project([p.x, p.y, p.z]).unwrap();
                    assert!(uv[0] > 0.0 && uv[0] < 640.0 && uv[1] > 0.0 && uv[1] < 480.0);
                }
            }
            for a in 0..n {
                for b in a + 1..n {
                    let gap = g.objects[a].footprint.distance(&g.objects[b].footprint);
                    let designed = g.near_pairs.contains(&(a, b));
                    assert!(gap >= 0.01 - 1e-9, "{a} {b} {gap}");
                    if designed {
                        assert!(gap <= 0.02 + 1e-9, "near pair {a} {b} at {gap}");
                    }
                }
            }
        }
        assert!(near >= 5, "only {near} near pairs in 24 scenes");
        assert!(counts.len() >= 4, "{counts:?}");
    }

    #[test]
    fn generation_is_deterministic_and_seeds_differ() {
        let cfg = SceneGenConfig::default();
        let a = generate(scene_seed(5, 2), &cfg).unwrap();
        let b = generate(scene_seed(5, 2), &cfg).unwrap();
        assert_eq!(a, b);
        let c = generate(scene_seed(5, 3), &cfg).unwrap();
        assert_ne!(a.scene, c.scene);
        assert_ne!(scene_seed(5, 2), scene_seed(2, 5));
        assert_ne!(scene_seed(0, 0), scene_seed(0, 1));
    }

    #[test]
    fn instances_carry_their_class_truth() {
        let cfg = SceneGenConfig::default();
        let mut seen = BTreeMap::new();
        for i in 0..30 {
            for o in generate(scene_seed(9, i), &cfg).unwrap().objects {
                let t = o.truth;
                match o.class {
                    ObjectClass::Can | ObjectClass::Sphere => {
                        let r = o.dims["radius"];
                        assert_eq!(t.footprint_short_side, Some(2.0 * r));
                        assert_eq!(t.inscribed_radius, Some(r));
                        assert_eq!(t.graspable_width, Some(2.0 * r));
                    }
                    ObjectClass::Box => {
                        let s = o.dims["length"].min(o.dims["width"]);
                        assert_eq!(t.footprint_short_side, Some(s));
                        assert_eq!(t.inscribed_radius, Some(s / 2.0));
                    }
                    ObjectClass::LTool => {
                        assert_eq!(t.graspable_width, Some(o.dims["handle_width"]));
                    }
                    ObjectClass::TTool => {
                        assert_eq!(t.graspable_width, Some(2.0 * o.dims["handle_radius"]));
                    }
                    _ => {}
                }
                // The world footprint's short side is the object frame's (yaw does not change it).
                let s = o.footprint.short_side();
                assert!(
                    (s - t.footprint_short_side.unwrap()).abs() < 1e-4,
                    "{} {s} {t:?}",
                    o.name
                );
                *seen.entry(o.class).or_insert(0) += 1;
            }
        }
        assert_eq!(seen.len(), CLASSES.len(), "{seen:?}");
    }

    #[test]
    fn every_object_shows_in_the_render() {
        let g = generate(scene_seed(3, 0), &SceneGenConfig::default()).unwrap();
        let r = crate::render(&g.scene, &g.camera, &g.noise, g.noise_seed).unwrap();
        for o in &g.objects {
            let n = r.labels.iter().filter(|&&l| l == o.label).count();
            assert!(n > 50, "{} has {n} pixels", o.name);
        }
    }

    #[test]
    fn bad_config_names_its_key() {
        let c = SceneGenConfig {
            objects_max: 2,
            ..SceneGenConfig::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "objects_max");
        let c = SceneGenConfig {
            distance_min: f64::NAN,
            ..SceneGenConfig::default()
        };
        assert!(matches!(generate(0, &c), Err(GenError::Config(e)) if e.key == "distance_min"));
        assert!(SceneGenConfig::default().validate().is_ok());
        let t: SceneGenConfig = toml::from_str("objects_min = 4\n").unwrap();
        assert_eq!(t.objects_min, 4);
        assert!(toml::from_str::<SceneGenConfig>("object_min = 4\n").is_err());
    }
}
