//! The object catalogue of the perception benchmark (issue 13, point 2): classes of tabletop
//! objects built from the renderer's shapes, their size distributions, and each instance's
//! analytic truth for the paper's three parallel-jaw feasibility checks (paper §"Logical
//! Constraints and Tool Affordances").
//!
//! Fixed before any perception fix was developed (the rule); never ease it to meet a
//! target.
//!
//! # Frame
//! Every object is a [`Shape::Compound`] in a frame whose origin lies on the table surface
//! (z = 0 is the contact plane, z up) at the centre of the footprint's axis-aligned bounds, so an
//! instance is placed by a planar position and a yaw alone ([`CatalogueObject::placed`]).
//!
//! # Classes and size distributions
//! Every dimension is drawn independently and uniformly from its range (m), in the order listed
//! ([`ObjectClass::distribution`] is the one source of these numbers):
//!
//! | class | shape | dimensions (m) |
//! |---|---|---|
//! | `box` | box | length, width ∈ [0.03, 0.14], height ∈ [0.03, 0.15] |
//! | `cylinder` | cylinder lying on its side (axis along x) | radius ∈ [0.015, 0.045], length ∈ [0.08, 0.22] |
//! | `sphere` | sphere | radius ∈ [0.02, 0.06] |
//! | `can` | upright cylinder | radius ∈ [0.025, 0.06], height ∈ [0.06, 0.18] |
//! | `fruit` | sphere with a smaller sphere on top (a pear) | radius ∈ [0.025, 0.05], top_ratio ∈ [0.5, 0.75] |
//! | `l_tool` | handle box and a head box at one end, to one side (an L) | handle_length ∈ [0.10, 0.18], handle_width ∈ [0.018, 0.03], handle_height ∈ [0.015, 0.03], head_length ∈ [0.05, 0.10], head_width ∈ [0.03, 0.045], head_height ∈ [0.02, 0.04] |
//! | `t_tool` | lying cylinder handle and a head box across its end (a hammer, a T) | handle_radius ∈ [0.009, 0.015], handle_length ∈ [0.12, 0.22], head_length ∈ [0.07, 0.13], head_width ∈ [0.032, 0.045], head_height ∈ [0.02, 0.035] |
//! | `mug` | upright cylinder with a vertical C-shaped handle of three boxes (a loop one sees through from the side) | radius ∈ [0.035, 0.045], height ∈ [0.08, 0.11], handle_reach ∈ [0.025, 0.035], handle_bar ∈ [0.007, 0.01], handle_width ∈ [0.012, 0.018] |
//! | `tape_roll` | ring of 16 boxes: the region between two regular 16-gons (the table is seen through the hole) | outer_apothem ∈ [0.045, 0.065], wall ∈ [0.01, 0.02], height ∈ [0.02, 0.05] |
//! | `flat` | thin box (a book, a board) | length ∈ [0.10, 0.24], width ∈ [0.06, 0.17], thickness ∈ [0.008, 0.03] |
//!
//! # Analytic truth ([`PhysicalTruth`])
//! Computed from the dimensions, never from an image:
//! - `footprint_short_side` (for `bbox`, feasible iff ≤ 2r): the short side of the minimum-area
//!   rectangle around the footprint: min(length, width) for a box, 2R for a disk, min(2R, L) for a
//!   lying cylinder, the rotating-calipers answer ([`Footprint::short_side`]) for the compound
//!   classes;
//! - `inscribed_radius` (for `morph`, feasible iff < r, the disk of radius r does not fit): half
//!   the short side of a rectangle, R of a disk, [`Footprint::inscribed_radius`] (within 1 mm)
//!   for the compound classes (an L's corner holds a disk larger than half its arm width);
//! - `graspable_width` (for `adv`, feasible iff ≤ 2r): the narrowest slice a parallel jaw can
//!   close across with free space beside both jaws: the short side for boxes, flat objects,
//!   spheres, cans and lying cylinders, the handle's width for the tools (sampled narrower than
//!   the head), the handle bar's tangential width for the mug, the wall for the tape roll (one
//!   jaw in the hole). `None` for `fruit`: the neck between its spheres is a view-dependent slice
//!   with no clean answer.

use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, PI};

use guider_core::vision::Pose;
use nalgebra::{Translation3, UnitQuaternion};
use rand_core::Rng;
use serde::{Deserialize, Serialize};

use crate::footprint::{Footprint, P2};
use crate::scene::{CompoundPart, SceneObject, Shape};

/// An object class of the catalogue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectClass {
    /// A box on its face.
    Box,
    /// A cylinder lying on its side.
    Cylinder,
    /// A sphere (a ball).
    Sphere,
    /// An upright cylinder.
    Can,
    /// A pear: a sphere and a smaller one on top.
    Fruit,
    /// An L-shaped tool: handle and a head to one side.
    LTool,
    /// A T-shaped tool: a round handle and a head across its end.
    TTool,
    /// A mug with a see-through handle.
    Mug,
    /// A ring (tape roll) with a see-through hole.
    TapeRoll,
    /// A thin box (a book).
    Flat,
}

/// Every class, in the order the scene generator draws from.
pub const CLASSES: [ObjectClass; 10] = [
    ObjectClass::Box,
    ObjectClass::Cylinder,
    ObjectClass::Sphere,
    ObjectClass::Can,
    ObjectClass::Fruit,
    ObjectClass::LTool,
    ObjectClass::TTool,
    ObjectClass::Mug,
    ObjectClass::TapeRoll,
    ObjectClass::Flat,
];

/// One dimension of a class and its uniform range (m, or 1 for a ratio).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DimRange {
    /// The dimension's key in [`CatalogueObject::dims`].
    pub key: &'static str,
    /// Lower end.
    pub min: f64,
    /// Upper end.
    pub max: f64,
}

/// Segments of the tape roll's ring.
pub const RING_SEGMENTS: usize = 16;

/// How far the mug handle's bars reach into the wall (m), so that handle and body overlap.
const MUG_BAR_INSET: f64 = 0.004;

/// How far the T-tool's head overlaps the handle's end (m).
const T_HEAD_OVERLAP: f64 = 0.005;

impl ObjectClass {
    /// The class name (`box`, `l_tool`, …), as serialised.
    pub fn name(self) -> &'static str {
        match self {
            ObjectClass::Box => "box",
            ObjectClass::Cylinder => "cylinder",
            ObjectClass::Sphere => "sphere",
            ObjectClass::Can => "can",
            ObjectClass::Fruit => "fruit",
            ObjectClass::LTool => "l_tool",
            ObjectClass::TTool => "t_tool",
            ObjectClass::Mug => "mug",
            ObjectClass::TapeRoll => "tape_roll",
            ObjectClass::Flat => "flat",
        }
    }

    /// The class's dimensions and their uniform ranges, in drawing order (the module doc's
    /// table).
    pub fn distribution(self) -> &'static [DimRange] {
        match self {
            ObjectClass::Box => &[
                DimRange {
                    key: "length",
                    min: 0.03,
                    max: 0.14,
                },
                DimRange {
                    key: "width",
                    min: 0.03,
                    max: 0.14,
                },
                DimRange {
                    key: "height",
                    min: 0.03,
                    max: 0.15,
                },
            ],
            ObjectClass::Cylinder => &[
                DimRange {
                    key: "radius",
                    min: 0.015,
                    max: 0.045,
                },
                DimRange {
                    key: "length",
                    min: 0.08,
                    max: 0.22,
                },
            ],
            ObjectClass::Sphere => &[DimRange {
                key: "radius",
                min: 0.02,
                max: 0.06,
            }],
            ObjectClass::Can => &[
                DimRange {
                    key: "radius",
                    min: 0.025,
                    max: 0.06,
                },
                DimRange {
                    key: "height",
                    min: 0.06,
                    max: 0.18,
                },
            ],
            ObjectClass::Fruit => &[
                DimRange {
                    key: "radius",
                    min: 0.025,
                    max: 0.05,
                },
                DimRange {
                    key: "top_ratio",
                    min: 0.5,
                    max: 0.75,
                },
            ],
            ObjectClass::LTool => &[
                DimRange {
                    key: "handle_length",
                    min: 0.10,
                    max: 0.18,
                },
                DimRange {
                    key: "handle_width",
                    min: 0.018,
                    max: 0.03,
                },
                DimRange {
                    key: "handle_height",
                    min: 0.015,
                    max: 0.03,
                },
                DimRange {
                    key: "head_length",
                    min: 0.05,
                    max: 0.10,
                },
                DimRange {
                    key: "head_width",
                    min: 0.03,
                    max: 0.045,
                },
                DimRange {
                    key: "head_height",
                    min: 0.02,
                    max: 0.04,
                },
            ],
            ObjectClass::TTool => &[
                DimRange {
                    key: "handle_radius",
                    min: 0.009,
                    max: 0.015,
                },
                DimRange {
                    key: "handle_length",
                    min: 0.12,
                    max: 0.22,
                },
                DimRange {
                    key: "head_length",
                    min: 0.07,
                    max: 0.13,
                },
                DimRange {
                    key: "head_width",
                    min: 0.032,
                    max: 0.045,
                },
                DimRange {
                    key: "head_height",
                    min: 0.02,
                    max: 0.035,
                },
            ],
            ObjectClass::Mug => &[
                DimRange {
                    key: "radius",
                    min: 0.035,
                    max: 0.045,
                },
                DimRange {
                    key: "height",
                    min: 0.08,
                    max: 0.11,
                },
                DimRange {
                    key: "handle_reach",
                    min: 0.025,
                    max: 0.035,
                },
                DimRange {
                    key: "handle_bar",
                    min: 0.007,
                    max: 0.01,
                },
                DimRange {
                    key: "handle_width",
                    min: 0.012,
                    max: 0.018,
                },
            ],
            ObjectClass::TapeRoll => &[
                DimRange {
                    key: "outer_apothem",
                    min: 0.045,
                    max: 0.065,
                },
                DimRange {
                    key: "wall",
                    min: 0.01,
                    max: 0.02,
                },
                DimRange {
                    key: "height",
                    min: 0.02,
                    max: 0.05,
                },
            ],
            ObjectClass::Flat => &[
                DimRange {
                    key: "length",
                    min: 0.10,
                    max: 0.24,
                },
                DimRange {
                    key: "width",
                    min: 0.06,
                    max: 0.17,
                },
                DimRange {
                    key: "thickness",
                    min: 0.008,
                    max: 0.03,
                },
            ],
        }
    }

    /// Draws an instance: every dimension uniform in its range, in order (one `next_u64` each).
    pub fn sample<R: Rng + ?Sized>(self, rng: &mut R) -> CatalogueObject {
        let dims = self
            .distribution()
            .iter()
            .map(|r| (r.key.to_string(), uniform(rng, r.min, r.max)))
            .collect();
        self.build(&dims)
            .expect("a class's own distribution names every dimension it reads")
    }

    /// The instance with the given dimensions (keys of [`ObjectClass::distribution`]; values
    /// need not lie in the ranges, so that tests can build exact cases). Errors name a missing
    /// or non-positive dimension.
    pub fn build(self, dims: &BTreeMap<String, f64>) -> Result<CatalogueObject, String> {
        let g = |k: &str| -> Result<f64, String> {
            match dims.get(k) {
                Some(&v) if v > 0.0 && v.is_finite() => Ok(v),
                Some(&v) => Err(format!(
                    "{}: dimension `{k}` = {v} must be positive",
                    self.name()
                )),
                None => Err(format!("{}: missing dimension `{k}`", self.name())),
            }
        };
        let b = match self {
            ObjectClass::Box => {
                let (l, w, h) = (g("length")?, g("width")?, g("height")?);
                let s = l.min(w);
                Built::new(vec![cuboid([0.0, 0.0, h / 2.0], [l, w, h])], h)
                    .piece(Footprint::rect(-l / 2.0, l / 2.0, -w / 2.0, w / 2.0))
                    .truth(Some(s), Some(s / 2.0), Some(s))
            }
            ObjectClass::Flat => {
                let (l, w, t) = (g("length")?, g("width")?, g("thickness")?);
                let s = l.min(w);
                Built::new(vec![cuboid([0.0, 0.0, t / 2.0], [l, w, t])], t)
                    .piece(Footprint::rect(-l / 2.0, l / 2.0, -w / 2.0, w / 2.0))
                    .truth(Some(s), Some(s / 2.0), Some(s))
            }
            ObjectClass::Cylinder => {
                let (r, l) = (g("radius")?, g("length")?);
                let s = (2.0 * r).min(l);
                Built::new(vec![cylinder_along_x([0.0, 0.0, r], r, l)], 2.0 * r)
                    .piece(Footprint::rect(-l / 2.0, l / 2.0, -r, r))
                    .truth(Some(s), Some(s / 2.0), Some(s))
            }
            ObjectClass::Sphere => {
                let r = g("radius")?;
                Built::new(vec![sphere([0.0, 0.0, r], r)], 2.0 * r)
                    .piece(Footprint::disk([0.0, 0.0], r))
                    .truth(Some(2.0 * r), Some(r), Some(2.0 * r))
            }
            ObjectClass::Can => {
                let (r, h) = (g("radius")?, g("height")?);
                Built::new(vec![upright_cylinder([0.0, 0.0, h / 2.0], r, h)], h)
                    .piece(Footprint::disk([0.0, 0.0], r))
                    .truth(Some(2.0 * r), Some(r), Some(2.0 * r))
            }
            ObjectClass::Fruit => {
                let (r, k) = (g("radius")?, g("top_ratio")?);
                let top = [0.0, 0.0, 1.75 * r];
                Built::new(
                    vec![sphere([0.0, 0.0, r], r), sphere(top, k * r)],
                    1.75 * r + k * r,
                )
                .piece(Footprint::disk([0.0, 0.0], r.max(k * r)))
                .truth(Some(2.0 * r.max(k * r)), Some(r.max(k * r)), None)
            }
            ObjectClass::LTool => {
                let (hl, hw, hh) = (g("handle_length")?, g("handle_width")?, g("handle_height")?);
                let (dl, dw, dh) = (g("head_length")?, g("head_width")?, g("head_height")?);
                // Handle along x centred on y = 0; the head at the +x end, reaching towards +y
                // from the handle's −y edge.
                let (hx0, hx1) = (hl / 2.0 - dw, hl / 2.0);
                let (hy0, hy1) = (-hw / 2.0, -hw / 2.0 + dl);
                Built::new(
                    vec![
                        cuboid([0.0, 0.0, hh / 2.0], [hl, hw, hh]),
                        cuboid(
                            [(hx0 + hx1) / 2.0, (hy0 + hy1) / 2.0, dh / 2.0],
                            [dw, dl, dh],
                        ),
                    ],
                    hh.max(dh),
                )
                .piece(Footprint::rect(-hl / 2.0, hl / 2.0, -hw / 2.0, hw / 2.0))
                .piece(Footprint::rect(hx0, hx1, hy0, hy1))
                .computed_truth(Some(hw.min(dw)))
            }
            ObjectClass::TTool => {
                let (r, hl) = (g("handle_radius")?, g("handle_length")?);
                let (dl, dw, dh) = (g("head_length")?, g("head_width")?, g("head_height")?);
                let cx = hl / 2.0 + dw / 2.0 - T_HEAD_OVERLAP;
                Built::new(
                    vec![
                        cylinder_along_x([0.0, 0.0, r], r, hl),
                        cuboid([cx, 0.0, dh / 2.0], [dw, dl, dh]),
                    ],
                    (2.0 * r).max(dh),
                )
                .piece(Footprint::rect(-hl / 2.0, hl / 2.0, -r, r))
                .piece(Footprint::rect(
                    cx - dw / 2.0,
                    cx + dw / 2.0,
                    -dl / 2.0,
                    dl / 2.0,
                ))
                .computed_truth(Some((2.0 * r).min(dw)))
            }
            ObjectClass::Mug => {
                let (r, h) = (g("radius")?, g("height")?);
                let (reach, t, w) = (g("handle_reach")?, g("handle_bar")?, g("handle_width")?);
                let (x0, x1) = (r - MUG_BAR_INSET, r + reach);
                let (z0, z1) = (0.2 * h, 0.8 * h);
                Built::new(
                    vec![
                        upright_cylinder([0.0, 0.0, h / 2.0], r, h),
                        cuboid([(x0 + x1) / 2.0, 0.0, z1 - t / 2.0], [x1 - x0, w, t]),
                        cuboid([(x0 + x1) / 2.0, 0.0, z0 + t / 2.0], [x1 - x0, w, t]),
                        cuboid([x1 - t / 2.0, 0.0, (z0 + z1) / 2.0], [t, w, z1 - z0]),
                    ],
                    h,
                )
                .piece(Footprint::disk([0.0, 0.0], r))
                .piece(Footprint::rect(x0, x1, -w / 2.0, w / 2.0))
                .computed_truth(Some(w))
            }
            ObjectClass::TapeRoll => {
                let (ao, wall, h) = (g("outer_apothem")?, g("wall")?, g("height")?);
                if wall >= ao {
                    return Err(format!(
                        "tape_roll: wall {wall} must be thinner than the outer apothem {ao}"
                    ));
                }
                let half_t = ao * (PI / RING_SEGMENTS as f64).tan();
                let mid = ao - wall / 2.0;
                let mut parts = Vec::new();
                let mut built = Built::new(Vec::new(), h);
                for i in 0..RING_SEGMENTS {
                    let a = 2.0 * PI * i as f64 / RING_SEGMENTS as f64;
                    let c = [mid * a.cos(), mid * a.sin()];
                    parts.push(CompoundPart {
                        pose: Pose::from_parts(
                            Translation3::new(c[0], c[1], h / 2.0),
                            UnitQuaternion::from_euler_angles(0.0, 0.0, a),
                        ),
                        shape: Shape::cuboid([wall, 2.0 * half_t, h]),
                    });
                    built = built.piece(Footprint::rotated_rect(c, [wall / 2.0, half_t], a));
                }
                built.parts = parts;
                built.computed_truth(Some(wall))
            }
        };
        Ok(b.finish(self, dims.clone()))
    }
}

/// A uniform draw in [lo, hi) from the top 53 bits of one `next_u64`.
pub fn uniform<R: Rng + ?Sized>(rng: &mut R, lo: f64, hi: f64) -> f64 {
    let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    lo + (hi - lo) * u
}

/// The analytic truth of one instance for the three parallel-jaw checks (m); `None` where the
/// class has no clean answer (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhysicalTruth {
    /// Short side of the footprint's minimum-area rectangle (`bbox`: feasible iff ≤ 2r).
    pub footprint_short_side: Option<f64>,
    /// Radius of the largest disk in the footprint (`morph`: feasible iff < r).
    pub inscribed_radius: Option<f64>,
    /// Narrowest graspable width (`adv`: feasible iff ≤ 2r).
    pub graspable_width: Option<f64>,
}

impl PhysicalTruth {
    /// The quantity check `check` is judged by (`bbox`, `morph`, `adv`), `None` for another
    /// check or where the class has no answer.
    pub fn value(&self, check: &str) -> Option<f64> {
        match check {
            "bbox" => self.footprint_short_side,
            "morph" => self.inscribed_radius,
            "adv" => self.graspable_width,
            _ => None,
        }
    }

    /// The threshold the quantity of `check` is compared with, for a jaw opening 2r (m): 2r for
    /// `bbox` and `adv`, r for `morph`.
    pub fn threshold(check: &str, jaw_opening: f64) -> Option<f64> {
        match check {
            "bbox" | "adv" => Some(jaw_opening),
            "morph" => Some(jaw_opening / 2.0),
            _ => None,
        }
    }

    /// The physical verdict of `check` for a jaw opening 2r: `bbox`/`adv` feasible iff the
    /// quantity ≤ 2r, `morph` iff the inscribed radius < r.
    pub fn feasible(&self, check: &str, jaw_opening: f64) -> Option<bool> {
        let v = self.value(check)?;
        let t = Self::threshold(check, jaw_opening)?;
        Some(if check == "morph" { v < t } else { v <= t })
    }
}

/// One drawn instance of a class, in its own frame (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct CatalogueObject {
    /// Its class.
    pub class: ObjectClass,
    /// Its dimensions by key (m, or 1 for a ratio).
    pub dims: BTreeMap<String, f64>,
    /// The shape (a compound), frame origin on the table at the footprint's centre.
    pub shape: Shape,
    /// The footprint in the object frame.
    pub footprint: Footprint,
    /// Height of the highest point above the table (m).
    pub height: f64,
    /// The analytic truth.
    pub truth: PhysicalTruth,
}

impl CatalogueObject {
    /// The scene object standing at `base = [x, y, z_table]`, turned by `yaw` (rad) about the
    /// vertical.
    pub fn placed(
        &self,
        name: impl Into<String>,
        base: [f64; 3],
        yaw: f64,
        colour: [u8; 3],
    ) -> SceneObject {
        SceneObject::new(
            name,
            self.shape.clone(),
            Pose::from_parts(
                Translation3::new(base[0], base[1], base[2]),
                UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            ),
            colour,
        )
    }
}

/// An instance under construction.
struct Built {
    parts: Vec<CompoundPart>,
    height: f64,
    footprint: Footprint,
    truth: PhysicalTruth,
}

impl Built {
    fn new(parts: Vec<CompoundPart>, height: f64) -> Self {
        Self {
            parts,
            height,
            footprint: Footprint { pieces: Vec::new() },
            truth: PhysicalTruth {
                footprint_short_side: None,
                inscribed_radius: None,
                graspable_width: None,
            },
        }
    }

    fn piece(mut self, p: Vec<P2>) -> Self {
        self.footprint.pieces.push(p);
        self
    }

    fn truth(mut self, short: Option<f64>, inscribed: Option<f64>, grasp: Option<f64>) -> Self {
        self.truth = PhysicalTruth {
            footprint_short_side: short,
            inscribed_radius: inscribed,
            graspable_width: grasp,
        };
        self
    }

    /// The short side and inscribed radius computed from the footprint.
    fn computed_truth(self, grasp: Option<f64>) -> Self {
        let (s, r) = (
            self.footprint.short_side(),
            self.footprint.inscribed_radius(),
        );
        self.truth(Some(s), Some(r), grasp)
    }

    /// Moves the frame origin to the centre of the footprint's bounds.
    fn finish(self, class: ObjectClass, dims: BTreeMap<String, f64>) -> CatalogueObject {
        let [x0, y0, x1, y1] = self.footprint.bounds();
        let c = [(x0 + x1) / 2.0, (y0 + y1) / 2.0];
        let shift = Pose::translation(-c[0], -c[1], 0.0);
        let parts = self
            .parts
            .into_iter()
            .map(|p| CompoundPart {
                pose: shift * p.pose,
                shape: p.shape,
            })
            .collect();
        CatalogueObject {
            class,
            dims,
            shape: Shape::Compound(parts),
            footprint: self.footprint.transformed([-c[0], -c[1]], 0.0),
            height: self.height,
            truth: self.truth,
        }
    }
}

fn at(c: [f64; 3], r: UnitQuaternion<f64>) -> Pose {
    Pose::from_parts(Translation3::new(c[0], c[1], c[2]), r)
}

fn cuboid(c: [f64; 3], size: [f64; 3]) -> CompoundPart {
    CompoundPart {
        pose: at(c, UnitQuaternion::identity()),
        shape: Shape::cuboid(size),
    }
}

fn sphere(c: [f64; 3], radius: f64) -> CompoundPart {
    CompoundPart {
        pose: at(c, UnitQuaternion::identity()),
        shape: Shape::Sphere { radius },
    }
}

fn upright_cylinder(c: [f64; 3], radius: f64, height: f64) -> CompoundPart {
    CompoundPart {
        pose: at(c, UnitQuaternion::identity()),
        shape: Shape::Cylinder {
            radius,
            half_height: height / 2.0,
        },
    }
}

fn cylinder_along_x(c: [f64; 3], radius: f64, length: f64) -> CompoundPart {
    // R_y(+90°) turns the local z axis onto x.
    CompoundPart {
        pose: at(c, UnitQuaternion::from_euler_angles(0.0, FRAC_PI_2, 0.0)),
        shape: Shape::Cylinder {
            radius,
            half_height: length / 2.0,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::ChaCha8Rng;
    use rand_core::SeedableRng;

    fn dims(kv: &[(&str, f64)]) -> BTreeMap<String, f64> {
        kv.iter().map(|&(k, v)| (k.to_string(), v)).collect()
    }

    #[test]
    fn every_class_samples_within_its_ranges_and_validates() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for class in CLASSES {
            for _ in 0..5 {
                let o = class.sample(&mut rng);
                assert_eq!(o.class, class);
                for r in class.distribution() {
                    let v = o.dims[r.key];
                    assert!(v >= r.min && v < r.max, "{} {} = {v}", class.name(), r.key);
                }
                assert!(o.shape.validate().is_ok());
                assert!(o.height > 0.0);
                // The frame origin is the footprint's bounds centre.
                let [x0, y0, x1, y1] = o.footprint.bounds();
                assert!((x0 + x1).abs() < 1e-12 && (y0 + y1).abs() < 1e-12);
                let t = o.truth;
                assert!(t.footprint_short_side.unwrap() > 0.0);
                assert!(t.inscribed_radius.unwrap() > 0.0);
                assert_eq!(t.graspable_width.is_none(), class == ObjectClass::Fruit);
            }
        }
    }

    #[test]
    fn truths_by_hand() {
        // A 0.10 × 0.06 × 0.05 box: short side 0.06 ≤ 0.085 (bbox feasible), inscribed 0.03 <
        // 0.0425 (morph feasible), graspable 0.06.
        let b = ObjectClass::Box
            .build(&dims(&[
                ("length", 0.10),
                ("width", 0.06),
                ("height", 0.05),
            ]))
            .unwrap();
        assert_eq!(b.truth.footprint_short_side, Some(0.06));
        assert_eq!(b.truth.inscribed_radius, Some(0.03));
        assert_eq!(b.truth.feasible("bbox", 0.085), Some(true));
        assert_eq!(b.truth.feasible("morph", 0.085), Some(true));
        // A can of radius 0.05: 0.10 > 0.085 and 0.05 ≥ 0.0425: infeasible by every check.
        let c = ObjectClass::Can
            .build(&dims(&[("radius", 0.05), ("height", 0.12)]))
            .unwrap();
        for check in ["bbox", "morph", "adv"] {
            assert_eq!(c.truth.feasible(check, 0.085), Some(false), "{check}");
        }
        assert_eq!(c.truth.feasible("suction", 0.085), None);
        // A lying cylinder r = 0.02, L = 0.15: short side 0.04, inscribed 0.02.
        let y = ObjectClass::Cylinder
            .build(&dims(&[("radius", 0.02), ("length", 0.15)]))
            .unwrap();
        assert_eq!(y.truth.footprint_short_side, Some(0.04));
        assert_eq!(y.truth.inscribed_radius, Some(0.02));
        assert!((y.height - 0.04).abs() < 1e-15);
        // An L tool: handle 0.15 × 0.025, head 0.08 long × 0.04 wide at the end. Footprint
        // bounds 0.15 × 0.08 (the head reaches 0.08 from the handle's edge); the minimum-area
        // rectangle is that box, short side 0.08; the graspable width is the handle's 0.025.
        let l = ObjectClass::LTool
            .build(&dims(&[
                ("handle_length", 0.15),
                ("handle_width", 0.025),
                ("handle_height", 0.02),
                ("head_length", 0.08),
                ("head_width", 0.04),
                ("head_height", 0.03),
            ]))
            .unwrap();
        assert!((l.truth.footprint_short_side.unwrap() - 0.08).abs() < 1e-12);
        assert_eq!(l.truth.graspable_width, Some(0.025));
        // The head (0.04 × 0.08) holds a disk of radius 0.02 at least; the corner where it
        // meets the handle a little more; far below r = 0.0425 (morph feasible).
        let ir = l.truth.inscribed_radius.unwrap();
        assert!(ir > 0.02 - 1e-3 && ir < 0.03, "{ir}");
        // Tape roll: outer apothem 0.05, wall 0.015. The regular 16-gon's minimum-area
        // rectangle is the square of side 2 · 0.05; the disk in the wall is about wall / 2
        // (slightly more at the 16 bends: at most wall / (2 cos(π/16)) = 0.00765).
        let t = ObjectClass::TapeRoll
            .build(&dims(&[
                ("outer_apothem", 0.05),
                ("wall", 0.015),
                ("height", 0.03),
            ]))
            .unwrap();
        assert!((t.truth.footprint_short_side.unwrap() - 0.10).abs() < 1e-9);
        let ir = t.truth.inscribed_radius.unwrap();
        assert!(ir > 0.0075 - 1e-3 && ir < 0.00765 + 1e-3, "{ir}");
        // The hole: the ring's centre is not in the footprint; a point in the wall is.
        assert!(!t.footprint.contains([0.0, 0.0]));
        assert!(t.footprint.contains([0.0, 0.043]));
        // Mug radius 0.04 with a 0.03 handle: short side 2R = 0.08 (the handle sticks out
        // along the long side), inscribed R = 0.04 (within the 256-gon's 3 µm), grasp 0.015.
        let m = ObjectClass::Mug
            .build(&dims(&[
                ("radius", 0.04),
                ("height", 0.1),
                ("handle_reach", 0.03),
                ("handle_bar", 0.008),
                ("handle_width", 0.015),
            ]))
            .unwrap();
        assert!((m.truth.footprint_short_side.unwrap() - 0.08).abs() < 1e-4);
        assert!((m.truth.inscribed_radius.unwrap() - 0.04).abs() < 1e-3);
        assert_eq!(m.truth.graspable_width, Some(0.015));
        assert_eq!(m.truth.feasible("adv", 0.085), Some(true));
        // Bad dimensions are named.
        let e = ObjectClass::Box
            .build(&dims(&[("length", 0.1)]))
            .unwrap_err();
        assert!(e.contains("`width`"), "{e}");
        let e = ObjectClass::Sphere
            .build(&dims(&[("radius", -1.0)]))
            .unwrap_err();
        assert!(e.contains("`radius`"), "{e}");
    }

    #[test]
    fn thresholds_follow_the_paper() {
        let t = PhysicalTruth {
            footprint_short_side: Some(0.085),
            inscribed_radius: Some(0.0425),
            graspable_width: None,
        };
        // bbox: min(w, h) ≤ 2r (equality feasible); morph: feasible iff the disk of radius r
        // does not fit (equality fits: infeasible).
        assert_eq!(t.feasible("bbox", 0.085), Some(true));
        assert_eq!(t.feasible("morph", 0.085), Some(false));
        assert_eq!(t.feasible("adv", 0.085), None);
        assert_eq!(PhysicalTruth::threshold("morph", 0.085), Some(0.0425));
    }
}
