//! Sensor artefacts of the simulated RGB-D camera (paper §"Discussion", limitations: "the RGB
//! camera ... occasionally produced extra masks under shadows or in areas with glare"): a
//! specular glare patch (bright colour, no depth in its core: the stereo matcher finds no
//! texture), a soft shadow (darker colour, depth unchanged), and a spurious depth blob (a patch
//! read a few centimetres too near, colour unchanged).
//!
//! Each view draws, from its own seeded stream, whether it has each kind (independently, with
//! the given probabilities) and then the patch: an ellipse with a random centre on a surface pixel
//! (for shadows and blobs: on the table), radius uniform in the given range (scaled with the image
//! width relative to 640 px), axis ratio in [0.5, 1] and random orientation. With ρ the
//! normalised elliptic radius (ρ ≤ 1 inside):
//! - glare: colour c → c + (255 − c) · 0.85 (1 − ρ²), depth 0 where ρ ≤ 0.7;
//! - shadow: colour × (k + (1 − k) · smoothstep(0.6, 1, ρ)), k = `shadow_darkening`;
//! - blob: depth − lift (m) where there is a reading, lift uniform in `blob_lift`.

use guider_core::vision::{DepthImage, RgbImage};
use serde::{Deserialize, Serialize};

use crate::seed::Draw;

/// Artefact probabilities and sizes (a world-file table, `[scan.artefacts]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArtefactSpec {
    /// Probability (1) that a view has a glare patch. Default 0.5; range [0, 1].
    pub glare_probability: f64,
    /// Radius range of a glare patch (px at 640 px width). Default [4, 10]; 0 < min ≤ max ≤ 200.
    pub glare_radius: [f64; 2],
    /// Probability (1) that a view has a shadow. Default 0.5; range [0, 1].
    pub shadow_probability: f64,
    /// Radius range of a shadow (px at 640 px width). Default [15, 40]; 0 < min ≤ max ≤ 200.
    pub shadow_radius: [f64; 2],
    /// Colour factor k in a shadow's core (1). Default 0.55; range (0, 1].
    pub shadow_darkening: f64,
    /// Probability (1) that a view has a spurious depth blob. Default 0.3; range [0, 1].
    pub blob_probability: f64,
    /// Radius range of a blob (px at 640 px width). Default [3, 6]; 0 < min ≤ max ≤ 200.
    pub blob_radius: [f64; 2],
    /// How much nearer than the surface a blob reads (m). Default [0.02, 0.06];
    /// 0 < min ≤ max ≤ 0.5.
    pub blob_lift: [f64; 2],
}

impl Default for ArtefactSpec {
    fn default() -> Self {
        Self {
            glare_probability: 0.5,
            glare_radius: [4.0, 10.0],
            shadow_probability: 0.5,
            shadow_radius: [15.0, 40.0],
            shadow_darkening: 0.55,
            blob_probability: 0.3,
            blob_radius: [3.0, 6.0],
            blob_lift: [0.02, 0.06],
        }
    }
}

impl ArtefactSpec {
    /// No artefacts at all.
    pub fn none() -> Self {
        Self {
            glare_probability: 0.0,
            shadow_probability: 0.0,
            blob_probability: 0.0,
            ..Self::default()
        }
    }

    /// Checks every range; the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (k, p) in [
            ("glare_probability", self.glare_probability),
            ("shadow_probability", self.shadow_probability),
            ("blob_probability", self.blob_probability),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err((k.into(), format!("{p} must lie in [0, 1]")));
            }
        }
        for (k, [a, b], hi) in [
            ("glare_radius", self.glare_radius, 200.0),
            ("shadow_radius", self.shadow_radius, 200.0),
            ("blob_radius", self.blob_radius, 200.0),
            ("blob_lift", self.blob_lift, 0.5),
        ] {
            if !(a > 0.0 && a <= b && b <= hi) {
                return Err((
                    k.into(),
                    format!("[{a}, {b}] must satisfy 0 < min ≤ max ≤ {hi}"),
                ));
            }
        }
        if !(self.shadow_darkening > 0.0 && self.shadow_darkening <= 1.0) {
            return Err((
                "shadow_darkening".into(),
                format!("{} must lie in (0, 1]", self.shadow_darkening),
            ));
        }
        Ok(())
    }
}

/// The kind of an artefact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ArtefactKind {
    /// Specular glare: bright colour, missing depth.
    Glare,
    /// Soft shadow: darker colour.
    Shadow,
    /// Spurious depth blob: depth too near.
    Blob,
}

/// One artefact put into a view (ground truth for "extra masks").
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Artefact {
    /// Kind.
    pub kind: ArtefactKind,
    /// Centre (u, v) in pixels.
    pub centre: [f64; 2],
    /// Semi-major axis (px).
    pub radius: f64,
}

/// An elliptic patch: centre, semi-axes and orientation.
struct Ellipse {
    c: [f64; 2],
    a: f64,
    b: f64,
    angle: f64,
}

impl Ellipse {
    /// ρ for pixel centre (u + ½, v + ½).
    fn rho(&self, u: usize, v: usize) -> f64 {
        let (dx, dy) = (u as f64 + 0.5 - self.c[0], v as f64 + 0.5 - self.c[1]);
        let (s, c) = self.angle.sin_cos();
        let (x, y) = (c * dx + s * dy, -s * dx + c * dy);
        ((x / self.a).powi(2) + (y / self.b).powi(2)).sqrt()
    }

    /// Pixel window covering the ellipse, clipped to the image: (u0, u1, v0, v1) inclusive.
    fn window(&self, w: usize, h: usize) -> Option<(usize, usize, usize, usize)> {
        let r = self.a.max(self.b) + 1.0;
        let u0 = (self.c[0] - r).floor().max(0.0) as usize;
        let v0 = (self.c[1] - r).floor().max(0.0) as usize;
        let u1 = ((self.c[0] + r).ceil() as usize).min(w.checked_sub(1)?);
        let v1 = ((self.c[1] + r).ceil() as usize).min(h.checked_sub(1)?);
        (u0 <= u1 && v0 <= v1).then_some((u0, u1, v0, v1))
    }
}

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A random pixel whose label satisfies `want` and that has a depth reading (up to 200 tries).
fn pick(
    draw: &mut Draw,
    labels: &[u16],
    depth: &DepthImage,
    want: impl Fn(u16) -> bool,
) -> Option<usize> {
    let n = labels.len();
    (0..200)
        .map(|_| draw.index(n))
        .find(|&i| want(labels[i]) && depth.mm[i] > 0)
}

/// Puts this view's artefacts into the images. `labels` are the renderer's (0 background, i + 1 for
/// scene object i); `table_label` is the label of the table top. Returns what was put where.
pub fn apply(
    spec: &ArtefactSpec,
    rgb: &mut RgbImage,
    depth: &mut DepthImage,
    labels: &[u16],
    table_label: u16,
    draw: &mut Draw,
) -> Vec<Artefact> {
    let (w, h) = (depth.width as usize, depth.height as usize);
    let mut out = Vec::new();
    if w == 0 || h == 0 || labels.len() != w * h || rgb.data.len() != w * h {
        return out;
    }
    let scale = w as f64 / 640.0;
    let kinds = [
        (
            ArtefactKind::Glare,
            spec.glare_probability,
            spec.glare_radius,
        ),
        (
            ArtefactKind::Shadow,
            spec.shadow_probability,
            spec.shadow_radius,
        ),
        (ArtefactKind::Blob, spec.blob_probability, spec.blob_radius),
    ];
    for (kind, p, [r0, r1]) in kinds {
        // Every draw is taken whether or not it is used, so a view's stream is fixed.
        let happens = draw.chance(p);
        let radius = draw.range(r0, r1) * scale;
        let ratio = draw.range(0.5, 1.0);
        let angle = draw.range(0.0, std::f64::consts::PI);
        let lift = draw.range(spec.blob_lift[0], spec.blob_lift[1]);
        let centre = match kind {
            ArtefactKind::Glare => pick(draw, labels, depth, |l| l > 0),
            _ => pick(draw, labels, depth, |l| l == table_label),
        };
        let (true, Some(c)) = (happens, centre) else {
            continue;
        };
        let e = Ellipse {
            c: [(c % w) as f64 + 0.5, (c / w) as f64 + 0.5],
            a: radius.max(0.5),
            b: (radius * ratio).max(0.5),
            angle,
        };
        let Some((u0, u1, v0, v1)) = e.window(w, h) else {
            continue;
        };
        for v in v0..=v1 {
            for u in u0..=u1 {
                let rho = e.rho(u, v);
                if rho > 1.0 {
                    continue;
                }
                let i = v * w + u;
                match kind {
                    ArtefactKind::Glare => {
                        let k = 0.85 * (1.0 - rho * rho);
                        rgb.data[i] = rgb.data[i].map(|ch| {
                            (ch as f64 + (255.0 - ch as f64) * k).round().min(255.0) as u8
                        });
                        if rho <= 0.7 {
                            depth.mm[i] = 0;
                        }
                    }
                    ArtefactKind::Shadow => {
                        let f = spec.shadow_darkening
                            + (1.0 - spec.shadow_darkening) * smoothstep(0.6, 1.0, rho);
                        rgb.data[i] = rgb.data[i].map(|ch| (ch as f64 * f).round() as u8);
                    }
                    ArtefactKind::Blob => {
                        let d = depth.mm[i];
                        if d > 0 {
                            let z = d as f64 - lift * 1000.0;
                            depth.mm[i] = if z >= 1.0 { z.round() as u16 } else { 0 };
                        }
                    }
                }
            }
        }
        out.push(Artefact {
            kind,
            centre: e.c,
            radius: e.a,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn images(w: u32, h: u32) -> (RgbImage, DepthImage, Vec<u16>) {
        let n = (w * h) as usize;
        (
            RgbImage {
                width: w,
                height: h,
                data: vec![[100, 100, 100]; n],
            },
            DepthImage {
                width: w,
                height: h,
                mm: vec![1000; n],
            },
            vec![1; n],
        )
    }

    #[test]
    fn each_kind_changes_what_it_claims() {
        let always = ArtefactSpec {
            glare_probability: 1.0,
            shadow_probability: 1.0,
            blob_probability: 1.0,
            ..ArtefactSpec::default()
        };
        assert_eq!(always.validate(), Ok(()));
        let (mut rgb, mut depth, labels) = images(160, 120);
        let arts = apply(&always, &mut rgb, &mut depth, &labels, 1, &mut Draw::new(5));
        assert_eq!(arts.len(), 3);
        let missing = depth.mm.iter().filter(|&&d| d == 0).count();
        let near = depth.mm.iter().filter(|&&d| d > 0 && d < 1000).count();
        let bright = rgb.data.iter().filter(|c| c[0] > 100).count();
        let dark = rgb.data.iter().filter(|c| c[0] < 100).count();
        assert!(
            missing > 0 && near > 0 && bright > 0 && dark > 0,
            "{missing} {near} {bright} {dark}"
        );
        // Blob lift is 2-6 cm: every lifted pixel reads 940..980 mm.
        assert!(depth
            .mm
            .iter()
            .all(|&d| d == 0 || d == 1000 || (940..=980).contains(&d)));
        // A glare's depth hole lies inside its patch: at most π (0.7 a)² pixels (a ≤ 10 · 0.25).
        assert!(
            missing as f64 <= std::f64::consts::PI * (0.7 * 2.5 + 1.5f64).powi(2),
            "{missing}"
        );
        // Nothing with zero probabilities, and the same stream gives the same artefacts.
        let (mut rgb2, mut depth2, _) = images(160, 120);
        assert!(apply(
            &ArtefactSpec::none(),
            &mut rgb2,
            &mut depth2,
            &labels,
            1,
            &mut Draw::new(5)
        )
        .is_empty());
        assert!(depth2.mm.iter().all(|&d| d == 1000));
        let (mut rgb3, mut depth3, _) = images(160, 120);
        let again = apply(
            &always,
            &mut rgb3,
            &mut depth3,
            &labels,
            1,
            &mut Draw::new(5),
        );
        assert_eq!(again, arts);
        assert_eq!(depth3, depth);
    }

    #[test]
    fn bad_values_name_their_key() {
        let s = ArtefactSpec {
            blob_lift: [0.05, 0.01],
            ..ArtefactSpec::default()
        };
        assert_eq!(s.validate().unwrap_err().0, "blob_lift");
        let s = ArtefactSpec {
            glare_probability: f64::NAN,
            ..ArtefactSpec::default()
        };
        assert_eq!(s.validate().unwrap_err().0, "glare_probability");
    }
}
