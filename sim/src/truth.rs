//! Ground truth of the goal table (paper §"Evaluation Metrics": "manually annotated ground-truth
//! labels generated offline from the known task instructions"; §"Logical Constraints and Tool
//! Affordances": which objects the gripper can take): per object its visible-surface centroid in
//! the snapshot, its grasp point and its true feasibility.
//!
//! Feasibility rule: an object is feasible for a parallel-jaw gripper of opening 2r when its
//! smallest horizontal width w_min (the narrowest span of its horizontal projection over all
//! directions, [`crate::shape_extent::min_horizontal_width`]) satisfies
//! w_min ≤ 2r − clearance (world `[gripper]`: 0.085 − 0.002 = 0.083 m for the Robotiq 2F-85). The
//! whole object is measured, as the paper's bounding-box check does, so a compound counts by its
//! widest part across its narrowest direction: the drill by its battery (0.08 m: feasible), the
//! hammer by its head (0.10 m: infeasible, although a person would take it by the handle).

use guider_render::{ObjectKind, Scene};

use crate::shape_extent::{min_horizontal_width, vertical_extent};
use crate::trial::TruthObject;
use crate::world::World;

/// Geometry of one object that the arm and the ground truth need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectGeometry {
    /// Grasp point (map frame, m).
    pub grasp_point: [f64; 3],
    /// Smallest horizontal width (m).
    pub min_width: f64,
    /// Whether the gripper can take it.
    pub feasible: bool,
    /// Highest z (m).
    pub top: f64,
}

/// The feasibility rule: w_min ≤ jaw_opening − clearance.
pub fn feasible(min_width: f64, jaw_opening: f64, clearance: f64) -> bool {
    min_width <= jaw_opening - clearance
}

/// Geometry of object `name` in region `region` (`None` for an unknown name).
pub fn object_geometry(world: &World, region: usize, name: &str) -> Option<ObjectGeometry> {
    let scene = world.scene(region);
    let o = scene.objects.get(scene.index_of(name)?)?;
    let g = &world.spec().gripper;
    let w = min_horizontal_width(o);
    Some(ObjectGeometry {
        grasp_point: world.grasp_point(region, name)?,
        min_width: w,
        feasible: feasible(w, g.jaw_opening, g.clearance),
        top: vertical_extent(o)[1],
    })
}

/// The ground truth of every object (kind `object`) of the region's scene, in scene order,
/// from the snapshot's noise-free centroids and labels (label i + 1 = `scene.objects[i]`).
pub fn object_truths(
    world: &World,
    region: usize,
    scene: &Scene,
    centroids: &[Option<[f64; 3]>],
    labels: &[u16],
) -> Vec<TruthObject> {
    let mut counts = vec![0usize; scene.objects.len()];
    for &l in labels {
        if l > 0 && (l as usize) <= counts.len() {
            counts[l as usize - 1] += 1;
        }
    }
    let region_name = &world.regions()[region].name;
    scene
        .objects
        .iter()
        .enumerate()
        .filter(|(_, o)| o.kind == ObjectKind::Object)
        .filter_map(|(i, o)| {
            let g = object_geometry(world, region, &o.name)?;
            Some(TruthObject {
                name: o.name.clone(),
                region: region_name.clone(),
                centroid_map: centroids.get(i).copied().flatten(),
                visible_pixels: counts[i],
                grasp_point_map: g.grasp_point,
                min_width: g.min_width,
                feasible: g.feasible,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rule_at_its_edge() {
        // 2F-85 with 2 mm clearance: 83 mm is the widest graspable width.
        assert!(feasible(0.083, 0.085, 0.002));
        assert!(!feasible(0.0831, 0.085, 0.002));
        assert!(feasible(0.05, 0.085, 0.002));
        assert!(!feasible(0.12, 0.085, 0.002));
    }
}
