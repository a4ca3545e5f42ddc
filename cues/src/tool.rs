//! The tool table and the grasp-feasibility contract (paper §"Logical Constraints and Tool
//! Affordances").
//!
//! A [`Tool`] is read from a TOML tool file (`configs/tools/<name>.toml`): jaw opening 2r, finger
//! thickness w_f, clearance and the names of the feasibility checks that apply to it. A feasibility
//! check ([`FeasibilityCheck`]) receives one object ([`ObjectView`]: its mask, the depth image, the
//! intrinsics and the metric scale γ) and the tool, and returns a [`Verdict`]: feasible or not, the
//! object's mask when feasible (the paper stores feasible objects' masks in M_bbox, M_morph,
//! M_adv-obj) and, for the advanced check, the feasible grasp rectangles.
//!
//! The metric scale is `γ = Z_obj / f_x` (m/px) with Z_obj the median valid depth over the mask
//! ([`metric_scale`]).
//!
//! Pixel geometry shared by the checks: pixel (u, v) is the unit square centred on (u, v)
//! (x right, y down, as OpenCV); hulls and rectangles use pixel centres.

use std::path::Path;

use guider_core::vision::{DepthImage, Intrinsics, Mask};
use guider_core::{params, ParamError, ParamSpec, Range};
use serde::Deserialize;

/// A tool (end effector) as the feasibility checks see it. All keys of a tool file are required:
/// a tool file describes hardware, so a forgotten key must not silently become the 2F-85's value.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tool {
    /// Tool name (letters, digits, `_`, `-`, `.`); e.g. `"robotiq_2f85"`.
    pub name: String,
    /// 2r: maximum jaw opening; m; 2F-85: 0.085; range (0, inf).
    pub jaw_opening: f64,
    /// w_f: finger thickness (the grasp rectangle's height); m; 2F-85: 0.00825; range (0, inf).
    pub finger_thickness: f64,
    /// Clearance added to the grasp rectangle's length for the clearance rectangle; m;
    /// 2F-85: 0.002; range [0, inf).
    pub clearance: f64,
    /// Names of the feasibility checks that apply to this tool (e.g. `["bbox", "morph", "adv"]`);
    /// unique, non-empty names; the list may be empty (no check applies).
    pub checks: Vec<String>,
}

/// The keys of a tool file.
pub const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        key: "name",
        symbol: "-",
        unit: "-",
        default: "\"robotiq_2f85\"",
        range: "non-empty, [A-Za-z0-9_.-]",
        doc: "tool name",
    },
    ParamSpec {
        key: "jaw_opening",
        symbol: "2r",
        unit: "m",
        default: "0.085",
        range: "(0, inf)",
        doc: "maximum jaw opening of the parallel-jaw gripper",
    },
    ParamSpec {
        key: "finger_thickness",
        symbol: "w_f",
        unit: "m",
        default: "0.00825",
        range: "(0, inf)",
        doc: "finger thickness: height of the grasp rectangles",
    },
    ParamSpec {
        key: "clearance",
        symbol: "-",
        unit: "m",
        default: "0.002",
        range: "[0, inf)",
        doc: "extra length of the clearance rectangle (free space for the last jaw travel)",
    },
    ParamSpec {
        key: "checks",
        symbol: "-",
        unit: "-",
        default: "[\"bbox\", \"morph\", \"adv\"]",
        range: "unique non-empty names",
        doc: "feasibility checks that apply to this tool",
    },
];

impl Default for Tool {
    /// The Robotiq 2F-85 of the paper.
    fn default() -> Self {
        Self {
            name: "robotiq_2f85".into(),
            jaw_opening: 0.085,
            finger_thickness: 0.00825,
            clearance: 0.002,
            checks: vec!["bbox".into(), "morph".into(), "adv".into()],
        }
    }
}

/// An error while reading a tool file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ToolError {
    /// The file could not be read.
    #[error("{path}: cannot read tool file: {msg}")]
    Io {
        /// The file.
        path: String,
        /// What the OS said.
        msg: String,
    },
    /// The file is not valid TOML.
    #[error("{path}: TOML syntax error: {msg}")]
    Syntax {
        /// The file.
        path: String,
        /// What the parser said.
        msg: String,
    },
    /// A key is missing, unknown, mistyped or out of range.
    #[error("{path}: {err}")]
    Key {
        /// The file.
        path: String,
        /// The key and what was expected.
        err: ParamError,
    },
}

impl Tool {
    /// r = 2r / 2: the radius of the circle that bounds the jaw opening (m).
    pub fn radius(&self) -> f64 {
        self.jaw_opening / 2.0
    }

    /// Whether the check named `name` applies to this tool.
    pub fn applies(&self, name: &str) -> bool {
        self.checks.iter().any(|c| c == name)
    }

    /// Checks every key.
    pub fn validate(&self) -> Result<(), ParamError> {
        let name_ok = |s: &str| {
            !s.is_empty()
                && s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        };
        if !name_ok(&self.name) {
            return Err(ParamError::new(
                "name",
                format!(
                    "{:?}: expected a non-empty name of letters, digits, `_`, `-`, `.`",
                    self.name
                ),
            ));
        }
        Range::POSITIVE.check("jaw_opening", self.jaw_opening)?;
        Range::POSITIVE.check("finger_thickness", self.finger_thickness)?;
        Range::NON_NEGATIVE.check("clearance", self.clearance)?;
        for (i, c) in self.checks.iter().enumerate() {
            if !name_ok(c) {
                return Err(ParamError::new(
                    format!("checks[{i}]"),
                    format!(
                        "{c:?}: expected a non-empty check name of letters, digits, `_`, `-`, `.`"
                    ),
                ));
            }
            if self.checks[..i].contains(c) {
                return Err(ParamError::new(
                    format!("checks[{i}]"),
                    format!("{c:?} is listed twice"),
                ));
            }
        }
        Ok(())
    }

    /// Parses and validates a tool table. Errors name the key (a missing key too).
    pub fn from_table(table: &toml::Table) -> Result<Tool, ParamError> {
        let tool: Tool = params::parse(table).map_err(|mut e| {
            if e.key.is_empty() {
                if let Some(rest) = e.msg.strip_prefix("missing field `") {
                    if let Some(end) = rest.find('`') {
                        e = ParamError::new(
                            &rest[..end],
                            "missing key (tool files state every key)",
                        );
                    }
                }
            }
            e
        })?;
        tool.validate()?;
        Ok(tool)
    }

    /// Reads and validates a tool file.
    pub fn load(path: &Path) -> Result<Tool, ToolError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ToolError::Io {
            path: p.clone(),
            msg: e.to_string(),
        })?;
        let table: toml::Table = toml::from_str(&text).map_err(|e| ToolError::Syntax {
            path: p.clone(),
            msg: e
                .to_string()
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" "),
        })?;
        Tool::from_table(&table).map_err(|err| ToolError::Key { path: p, err })
    }
}

/// One object as a feasibility check sees it.
#[derive(Debug, Clone, Copy)]
pub struct ObjectView<'a> {
    /// The object's mask (image size).
    pub mask: &'a Mask,
    /// The depth image.
    pub depth: &'a DepthImage,
    /// The camera intrinsics.
    pub intrinsics: &'a Intrinsics,
    /// γ: metric scale (m/px); NaN when it could not be estimated (the checks then answer
    /// infeasible with [`CheckError::NoMetricScale`]).
    pub gamma: f64,
}

impl<'a> ObjectView<'a> {
    /// A view with γ from [`metric_scale`] (NaN when there is none).
    pub fn new(mask: &'a Mask, depth: &'a DepthImage, intrinsics: &'a Intrinsics) -> Self {
        Self {
            mask,
            depth,
            intrinsics,
            gamma: metric_scale(mask, depth, intrinsics).unwrap_or(f64::NAN),
        }
    }
}

/// γ = Z_obj / f_x (m/px), Z_obj the median valid depth (m) over the mask (the mean of the two
/// middle values for an even count, as `numpy.median`).
///
/// `None` when the mask and the depth image differ in size, when no masked pixel has a reading,
/// or when f_x is not finite and positive.
pub fn metric_scale(mask: &Mask, depth: &DepthImage, intrinsics: &Intrinsics) -> Option<f64> {
    let n = mask.width as usize * mask.height as usize;
    if mask.width != depth.width
        || mask.height != depth.height
        || mask.data.len() != n
        || depth.mm.len() != n
        || !(intrinsics.fx.is_finite() && intrinsics.fx > 0.0)
    {
        return None;
    }
    let mut z: Vec<u16> = mask
        .data
        .iter()
        .zip(&depth.mm)
        .filter(|&(&m, &d)| m && d > 0)
        .map(|(_, &d)| d)
        .collect();
    if z.is_empty() {
        return None;
    }
    let k = z.len() / 2;
    let (_, &mut hi, _) = z.select_nth_unstable(k);
    let median_mm = if z.len() % 2 == 1 {
        hi as f64
    } else {
        let lo = *z[..k]
            .iter()
            .max()
            .expect("k >= 1 for an even, non-empty count");
        (lo as f64 + hi as f64) / 2.0
    };
    Some(median_mm / 1000.0 / intrinsics.fx)
}

/// Why a check could not run (its verdict is then infeasible).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CheckError {
    /// The mask has no set pixel.
    #[error("the object mask is empty")]
    EmptyMask,
    /// The mask's data does not match its size.
    #[error("the mask holds {len} values for a {width}×{height} image")]
    MaskShape {
        /// Width (px).
        width: u32,
        /// Height (px).
        height: u32,
        /// Values held.
        len: usize,
    },
    /// γ is not finite and positive (no valid depth on the mask, or f_x unusable).
    #[error("no metric scale γ (no valid depth on the object, or f_x unusable): got {gamma}")]
    NoMetricScale {
        /// The γ received.
        gamma: f64,
    },
    /// γ is so small that the tool's footprint dwarfs the image.
    #[error("metric scale γ = {gamma} m/px makes the tool footprint {size_px} px, more than twice the image")]
    ScaleOutOfRange {
        /// The γ received.
        gamma: f64,
        /// max(w_f, clearance) / γ (px).
        size_px: f64,
    },
    /// The tool table is invalid.
    #[error("invalid tool: {0}")]
    Tool(ParamError),
}

/// A grasp rectangle in pixel coordinates: the jaws close along the `length` axis (direction
/// `angle`), the fingers are `height` thick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspRect {
    /// Centre (x = u, y = v) (px).
    pub centre: [f64; 2],
    /// Length along the closing direction (Δ⊥ for the main rectangle) (px).
    pub length: f64,
    /// Height across it (w_f / γ) (px).
    pub height: f64,
    /// Direction of the length axis (rad, from +x toward +y, i.e. clockwise on screen).
    pub angle: f64,
    /// Cov_main of this grasp (fraction of the main rectangle's pixels on the object).
    pub cov_main: f64,
    /// Cov_extra of this grasp (see `adv_feasibility::ExtraRegion`).
    pub cov_extra: f64,
}

impl GraspRect {
    /// The pixel columns of row `v` whose centres lie in the rectangle (closed), as an inclusive
    /// range, or `None` when there are none.
    pub fn row_span(&self, v: i64) -> Option<(i64, i64)> {
        let (s, c) = self.angle.sin_cos();
        // Length axis n = (c, s), height axis e = (−s, c).
        let dy = v as f64 - self.centre[1];
        let interval = |ax: f64, ay: f64, half: f64| -> Option<(f64, f64)> {
            let k = ay * dy;
            if ax.abs() < 1e-12 {
                (k.abs() <= half).then_some((f64::NEG_INFINITY, f64::INFINITY))
            } else {
                let (a, b) = ((-half - k) / ax, (half - k) / ax);
                Some((a.min(b), a.max(b)))
            }
        };
        let (a1, b1) = interval(c, s, self.length / 2.0)?;
        let (a2, b2) = interval(-s, c, self.height / 2.0)?;
        let lo = (self.centre[0] + a1.max(a2)).ceil();
        let hi = (self.centre[0] + b1.min(b2)).floor();
        (lo <= hi && lo.is_finite() && hi.is_finite()).then_some((lo as i64, hi as i64))
    }

    /// The range of rows that may hold pixels of the rectangle (inclusive).
    pub fn row_range(&self) -> (i64, i64) {
        let (s, c) = self.angle.sin_cos();
        let ext = (s.abs() * self.length + c.abs() * self.height) / 2.0;
        (
            (self.centre[1] - ext).floor() as i64,
            (self.centre[1] + ext).ceil() as i64,
        )
    }

    /// Sets the rectangle's pixels (centres inside) in `mask`; pixels outside the image are skipped.
    pub fn rasterise_into(&self, mask: &mut Mask) {
        let (w, h) = (mask.width as i64, mask.height as i64);
        if mask.data.len() != (w * h) as usize {
            return;
        }
        let (r0, r1) = self.row_range();
        for v in r0.max(0)..=r1.min(h - 1) {
            if let Some((a, b)) = self.row_span(v) {
                let (a, b) = (a.max(0), b.min(w - 1));
                for u in a..=b {
                    mask.data[(v * w + u) as usize] = true;
                }
            }
        }
    }
}

/// The answer of a feasibility check for one object.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Whether the object is feasible for the tool by this check.
    pub feasible: bool,
    /// The object's mask when feasible, else an empty mask of the same size.
    pub mask: Mask,
    /// The feasible grasp rectangles (advanced check only; empty otherwise).
    pub rects: Vec<GraspRect>,
    /// Why the check could not run, if it could not (then `feasible` is false).
    pub error: Option<CheckError>,
}

impl Verdict {
    /// Feasible or not by `feasible`, with the object's mask when feasible.
    pub fn of(obj_mask: &Mask, feasible: bool, rects: Vec<GraspRect>) -> Self {
        Self {
            feasible,
            mask: if feasible {
                obj_mask.clone()
            } else {
                Mask::empty(obj_mask.width, obj_mask.height)
            },
            rects,
            error: None,
        }
    }

    /// Infeasible because the check could not run.
    pub fn unchecked(obj_mask: &Mask, error: CheckError) -> Self {
        // A malformed mask (data not matching its size) gets a 0 × 0 mask: its size cannot be trusted.
        let n = obj_mask.width as usize * obj_mask.height as usize;
        let mask = if obj_mask.data.len() == n {
            Mask::empty(obj_mask.width, obj_mask.height)
        } else {
            Mask::empty(0, 0)
        };
        Self {
            feasible: false,
            mask,
            rects: Vec::new(),
            error: Some(error),
        }
    }
}

/// A grasp-feasibility check: the contract a tool's plugin implements.
pub trait FeasibilityCheck: Send + Sync {
    /// The check's name as listed in a tool's `checks` (e.g. `"bbox"`).
    fn name(&self) -> &str;
    /// The verdict for one object and tool.
    fn check(&self, obj: &ObjectView, tool: &Tool) -> Verdict;
}

/// Inclusive bounding box `[u_min, v_min, u_max, v_max]` of the set pixels.
pub type PixelBounds = [u32; 4];

/// The checks every feasibility check makes first: the tool is valid, the mask is well formed and
/// not empty, γ is finite and positive. Returns the mask's bounding box.
pub fn precheck(obj: &ObjectView, tool: &Tool) -> Result<PixelBounds, CheckError> {
    tool.validate().map_err(CheckError::Tool)?;
    let m = obj.mask;
    let (w, h) = (m.width as usize, m.height as usize);
    if m.data.len() != w * h {
        return Err(CheckError::MaskShape {
            width: m.width,
            height: m.height,
            len: m.data.len(),
        });
    }
    let b = mask_bounds(m).ok_or(CheckError::EmptyMask)?;
    if !(obj.gamma.is_finite() && obj.gamma > 0.0) {
        return Err(CheckError::NoMetricScale { gamma: obj.gamma });
    }
    Ok(b)
}

/// Bounding box of the set pixels of a well-formed mask, `None` when it is empty (or malformed).
pub fn mask_bounds(mask: &Mask) -> Option<PixelBounds> {
    let w = mask.width as usize;
    if w == 0 || mask.data.len() != w * mask.height as usize {
        return None;
    }
    let mut b: Option<PixelBounds> = None;
    for (v, row) in mask.data.chunks_exact(w).enumerate() {
        let (Some(a), Some(z)) = (row.iter().position(|&x| x), row.iter().rposition(|&x| x)) else {
            continue;
        };
        let (a, z, v) = (a as u32, z as u32, v as u32);
        b = Some(match b {
            None => [a, v, z, v],
            Some([u0, v0, u1, _]) => [u0.min(a), v0, u1.max(z), v],
        });
    }
    b
}

#[cfg(test)]
pub(crate) mod testkit {
    //! Synthetic objects at a constant 1 m in front of a camera with f_x = 615 px
    //! (γ = 1/615 m/px).
    use super::*;

    pub const W: u32 = 200;
    pub const H: u32 = 200;

    pub fn intrinsics() -> Intrinsics {
        Intrinsics {
            width: W,
            height: H,
            fx: 615.0,
            fy: 615.0,
            cx: 100.0,
            cy: 100.0,
        }
    }

    pub fn depth_1m() -> DepthImage {
        DepthImage {
            width: W,
            height: H,
            mm: vec![1000; (W * H) as usize],
        }
    }

    /// A mask from a predicate on pixel centres.
    pub fn mask_from(f: impl Fn(f64, f64) -> bool) -> Mask {
        let mut m = Mask::empty(W, H);
        for v in 0..H {
            for u in 0..W {
                m.data[(v * W + u) as usize] = f(u as f64, v as f64);
            }
        }
        m
    }

    /// Axis-aligned box of pixels [u0, u0 + w) × [v0, v0 + h).
    pub fn boxed(u0: u32, v0: u32, w: u32, h: u32) -> Mask {
        mask_from(|u, v| {
            u >= u0 as f64 && u < (u0 + w) as f64 && v >= v0 as f64 && v < (v0 + h) as f64
        })
    }

    /// Pixels whose centre lies within `r` of (cx, cy).
    pub fn disk(cx: f64, cy: f64, r: f64) -> Mask {
        mask_from(|u, v| (u - cx).powi(2) + (v - cy).powi(2) <= r * r)
    }

    pub fn or(a: &Mask, b: &Mask) -> Mask {
        let mut m = a.clone();
        for (x, &y) in m.data.iter_mut().zip(&b.data) {
            *x |= y;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::testkit::*;
    use super::*;

    #[test]
    fn the_bundled_tool_file_loads() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/tools/robotiq_2f85.toml");
        let tool = Tool::load(&path).unwrap();
        assert_eq!(tool, Tool::default());
        assert_eq!(tool.radius(), 0.0425);
        assert!(tool.applies("morph") && !tool.applies("suction"));
    }

    #[test]
    fn bad_tool_files_name_their_key() {
        let key = |s: &str| {
            Tool::from_table(&toml::from_str(s).unwrap())
                .unwrap_err()
                .key
        };
        let full = "name = \"g\"\njaw_opening = 0.085\nfinger_thickness = 0.008\nclearance = 0.002\nchecks = [\"bbox\"]\n";
        assert!(Tool::from_table(&toml::from_str(full).unwrap()).is_ok());
        assert_eq!(
            key(&full.replace("jaw_opening = 0.085\n", "")),
            "jaw_opening"
        );
        assert_eq!(key(&full.replace("0.085", "-0.085")), "jaw_opening");
        assert_eq!(key(&full.replace("0.085", "nan")), "jaw_opening");
        assert_eq!(key(&full.replace("0.008", "0.0")), "finger_thickness");
        assert_eq!(key(&full.replace("0.002", "-1e-3")), "clearance");
        assert_eq!(
            key(&full.replace("[\"bbox\"]", "[\"bbox\", \"bbox\"]")),
            "checks[1]"
        );
        assert_eq!(key(&full.replace("[\"bbox\"]", "[\"\"]")), "checks[0]");
        assert_eq!(key(&full.replace("\"g\"", "\"a b\"")), "name");
        assert_eq!(key(&format!("{full}jaw_openning = 0.1\n")), "jaw_openning");
        let e = Tool::load(Path::new("/nonexistent/tool.toml")).unwrap_err();
        assert!(matches!(e, ToolError::Io { .. }), "{e}");
    }

    #[test]
    fn metric_scale_is_the_median_depth_over_fx() {
        let mask = boxed(10, 10, 2, 2);
        let mut depth = depth_1m();
        // Masked depths 900, 1000, 1100 and one missing reading: median 1000 mm → 1.0 / 615.
        for (u, v, d) in [(10, 10, 900), (11, 10, 1100), (10, 11, 0)] {
            depth.mm[v * W as usize + u] = d;
        }
        let g = metric_scale(&mask, &depth, &intrinsics()).unwrap();
        assert!((g - 1.0 / 615.0).abs() < 1e-15, "{g}");
        // Even count: 900, 1100 → 1000 mm; 900, 1000 → 950 mm.
        depth.mm[11 * W as usize + 11] = 0;
        let g = metric_scale(&mask, &depth, &intrinsics()).unwrap();
        assert!((g - 1.0 / 615.0).abs() < 1e-15, "{g}");
        depth.mm[10 * W as usize + 11] = 1000;
        let g = metric_scale(&mask, &depth, &intrinsics()).unwrap();
        assert!((g - 0.95 / 615.0).abs() < 1e-15, "{g}");
        // No reading, size mismatch, unusable f_x.
        let zero = DepthImage {
            width: W,
            height: H,
            mm: vec![0; (W * H) as usize],
        };
        assert_eq!(metric_scale(&mask, &zero, &intrinsics()), None);
        let small = DepthImage {
            width: 2,
            height: 2,
            mm: vec![1000; 4],
        };
        assert_eq!(metric_scale(&mask, &small, &intrinsics()), None);
        let k = Intrinsics {
            fx: f64::NAN,
            ..intrinsics()
        };
        assert_eq!(metric_scale(&mask, &depth_1m(), &k), None);
        assert!(ObjectView::new(&mask, &zero, &intrinsics()).gamma.is_nan());
    }

    #[test]
    fn rectangles_rasterise_by_pixel_centres() {
        // Axis-aligned 4 × 2 centred at (10, 10): centres x ∈ [8, 12], y ∈ [9, 11] → 5 × 3.
        let r = GraspRect {
            centre: [10.0, 10.0],
            length: 4.0,
            height: 2.0,
            angle: 0.0,
            cov_main: 1.0,
            cov_extra: 0.0,
        };
        let mut m = Mask::empty(W, H);
        r.rasterise_into(&mut m);
        assert_eq!(m.count(), 15);
        assert_eq!(mask_bounds(&m), Some([8, 9, 12, 11]));
        // The same rectangle turned by 90°: 3 × 5.
        let mut m = Mask::empty(W, H);
        GraspRect {
            angle: std::f64::consts::FRAC_PI_2,
            ..r
        }
        .rasterise_into(&mut m);
        assert_eq!(mask_bounds(&m), Some([9, 8, 11, 12]));
        // Off the image: clipped, no panic.
        let mut m = Mask::empty(W, H);
        GraspRect {
            centre: [-1.0, 0.0],
            ..r
        }
        .rasterise_into(&mut m);
        assert_eq!(m.count(), 2 * 2);
    }

    #[test]
    fn precheck_reports_why() {
        let (d, k, t) = (depth_1m(), intrinsics(), Tool::default());
        let empty = Mask::empty(W, H);
        let v = ObjectView::new(&empty, &d, &k);
        assert_eq!(precheck(&v, &t), Err(CheckError::EmptyMask));
        let bad = Mask {
            width: W,
            height: H,
            data: vec![true; 3],
        };
        let v = ObjectView::new(&bad, &d, &k);
        assert!(matches!(
            precheck(&v, &t),
            Err(CheckError::MaskShape { len: 3, .. })
        ));
        let m = boxed(5, 6, 3, 4);
        let v = ObjectView {
            gamma: 0.0,
            ..ObjectView::new(&m, &d, &k)
        };
        assert!(matches!(
            precheck(&v, &t),
            Err(CheckError::NoMetricScale { .. })
        ));
        let v = ObjectView::new(&m, &d, &k);
        assert_eq!(precheck(&v, &t), Ok([5, 6, 7, 9]));
        let bad_tool = Tool {
            jaw_opening: -1.0,
            ..Tool::default()
        };
        assert!(matches!(precheck(&v, &bad_tool), Err(CheckError::Tool(_))));
    }
}
