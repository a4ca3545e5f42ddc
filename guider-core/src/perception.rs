//! The data contracts of the manipulation-phase perception stages (paper §"Manipulation Phase:
//! Perceptual Processing and Object Identification"): what flows from the RGB-D snapshot through
//! the point-cloud, saliency, segmentation, feasibility and pooling stages to the object list.

use std::collections::BTreeMap;
use std::sync::Arc;

use crate::vision::{DepthImage, FloatMap, Intrinsics, Mask, Pose, RgbImage};

/// One RGB-D snapshot: the first RGB frame and raw depth stored at the scan (paper §"Scene
/// Acquisition"), with the camera's intrinsics and its optical frame in the base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Time of the snapshot (ns).
    pub t_ns: i64,
    /// Colour image.
    pub rgb: RgbImage,
    /// Depth image (mm, 0 = no reading), same size as `rgb`.
    pub depth: DepthImage,
    /// Pinhole intrinsics of both images.
    pub intrinsics: Intrinsics,
    /// Camera optical frame in the base frame (`p_base = R p_cam + t`); identity when unknown.
    pub pose: Pose,
}

/// Shared handle to a snapshot.
pub type SnapshotRef = Arc<Snapshot>;

/// A fitted support plane `n·x + d = 0` in the base frame, unit normal toward the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneInfo {
    /// Unit normal (points toward the camera).
    pub normal: [f64; 3],
    /// Offset d.
    pub offset: f64,
}

/// A point cloud in the base frame, built up along the point-cloud stages.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    /// Points (m, base frame).
    pub points: Vec<[f64; 3]>,
    /// Per point, the same point in the camera's optical frame (m), as computed before the pose
    /// was applied; empty when not kept. The plane removal and the clustering work on these, so
    /// that the pose, which enters only through the final transform to the base frame, cannot
    /// change any of their discrete decisions (voxel cells, RANSAC samples, neighbours, merges).
    pub camera_points: Vec<[f64; 3]>,
    /// Per point, the index `v · width + u` of a source pixel in the snapshot (for projection
    /// back to the image); empty when the cloud has no pixel origin.
    pub pixels: Vec<u32>,
    /// Per point, the unit normal; empty until normals are estimated.
    pub normals: Vec<[f64; 3]>,
    /// Per point, the cluster label (−1 = noise); empty until clustered.
    pub labels: Vec<i32>,
    /// Cluster centroids (m, base frame), in label order.
    pub centroids: Vec<[f64; 3]>,
    /// The removed support plane, once fitted.
    pub plane: Option<PlaneInfo>,
    /// Why the cloud is empty or partial (e.g. "no plane found"), for the command to report.
    pub warnings: Vec<String>,
}

/// A continuous saliency map S in [0, 1] and its thresholded mask B.
#[derive(Debug, Clone, PartialEq)]
pub struct SaliencyMap {
    /// S.
    pub s: FloatMap,
    /// B = S > τ.
    pub b: Mask,
}

/// One prompted instance mask.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    /// The mask.
    pub mask: Mask,
    /// Its confidence in [0, 1].
    pub confidence: f64,
    /// The prompt it answers (index into the prompts), if any.
    pub prompt: Option<usize>,
    /// Whether it survived the filters (area, confidence).
    pub kept: bool,
}

/// Prompted instance segmentation: every mask and their OR-merge F over the kept ones.
#[derive(Debug, Clone, PartialEq)]
pub struct Instances {
    /// Prompts (pixel coordinates u, v).
    pub prompts: Vec<[f64; 2]>,
    /// Every mask, kept or not.
    pub masks: Vec<Instance>,
    /// F = OR of the kept masks.
    pub merged: Mask,
}

/// A per-pixel field (the fused map P and the cascade's stages) with the z-buffer of salient
/// pixels' depth.
#[derive(Debug, Clone, PartialEq)]
pub struct PixelField {
    /// The field.
    pub p: FloatMap,
    /// Depth (m) of pixels with P > 0; 0 elsewhere.
    pub zbuffer: FloatMap,
    /// Named intermediate maps, in the order they were computed.
    pub stages: Vec<(String, FloatMap)>,
}

/// A grasp rectangle found by a feasibility check (pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspRect {
    /// Centre (u, v).
    pub centre: [f64; 2],
    /// Length along the closing direction (px).
    pub length: f64,
    /// Height (finger thickness, px).
    pub height: f64,
    /// Angle of the closing direction from the u axis (rad).
    pub angle: f64,
}

/// One object's verdict from one feasibility check.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectVerdict {
    /// Whether the tool can grasp the object by this check (false when not judged).
    pub feasible: bool,
    /// Why the check could not judge the object (e.g. no depth on the mask); `None` when it did.
    pub reason: Option<String>,
    /// Grasp rectangles (advanced check).
    pub rects: Vec<GraspRect>,
}

impl ObjectVerdict {
    /// The verdict, or `None` when the check could not judge the object (it has a reason).
    pub fn judged(&self) -> Option<bool> {
        self.reason.is_none().then_some(self.feasible)
    }
}

/// A feasibility check's result over every candidate object.
#[derive(Debug, Clone, PartialEq)]
pub struct Feasibility {
    /// Check name (`bbox`, `morph`, `adv`, or a tool plugin's own).
    pub check: String,
    /// Per candidate object (connected components of F, in order), the verdict.
    pub verdicts: Vec<ObjectVerdict>,
    /// The masks the cascade multiplies by, by name (`bbox`; `adv_obj`, `adv_rect`; ...).
    pub masks: Vec<(String, Mask)>,
    /// The pixels of the candidate objects the check could not judge (their verdict has a
    /// reason); empty when it judged every one.
    pub unjudged: Mask,
}

/// One object hypothesis leaving perception.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Identifier (`obj_0`, ...), in pooled order.
    pub id: String,
    /// Its pixels.
    pub mask: Mask,
    /// Pixel count.
    pub pixels: usize,
    /// Bounding box [u_min, v_min, u_max, v_max].
    pub bbox: [u32; 4],
    /// Centroid (m): base frame (camera frame when the snapshot has no pose).
    pub centroid: [f64; 3],
    /// Pooled score g_i, the object's p_i(0).
    pub g: f64,
    /// Verdict per feasibility check name that ran; `None` when that check did not judge this
    /// object (the reason is in `not_judged`).
    pub feasible: BTreeMap<String, Option<bool>>,
    /// Why a check did not judge this object, per check name (only the checks whose
    /// `feasible` entry is `None`).
    pub not_judged: BTreeMap<String, String>,
}

/// The object list.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Detections {
    /// Objects in pooled order (descending g).
    pub objects: Vec<Detection>,
    /// Warnings (e.g. "no plane found") that explain an empty or partial answer.
    pub warnings: Vec<String>,
}

impl Detections {
    /// The objects as object hypotheses for a manipulation layer: c_i the centroid,
    /// p_i(0) = g_i.
    pub fn object_specs(&self) -> Vec<crate::ObjectSpec> {
        self.objects
            .iter()
            .map(|o| crate::ObjectSpec {
                id: o.id.clone(),
                centroid: o.centroid,
                p0: o.g,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_verdict_with_a_reason_is_not_judged() {
        let mut v = ObjectVerdict {
            feasible: true,
            reason: None,
            rects: Vec::new(),
        };
        assert_eq!(v.judged(), Some(true));
        v.feasible = false;
        assert_eq!(v.judged(), Some(false));
        v.reason = Some("no metric scale".into());
        assert_eq!(v.judged(), None);
    }
}
