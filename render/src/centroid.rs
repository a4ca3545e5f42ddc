//! Ground-truth visible centroids: what the perception chain's object centroids (paper
//! §"Plane Removal and Clustering", computed from the reprojected points of §"Point Cloud
//! representation") should come out as.
//!
//! For each scene object, the mean world-frame position of the surface points its pixels see in a
//! noise-free render (one point per pixel centre, nearest hit). This is a per-pixel average, so it
//! weights a surface by its image area, as a centroid of the reprojected depth pixels does.

use crate::camera::{Camera, PIXEL_CENTRE};
use crate::error::RenderError;
use crate::render::trace;
use crate::scene::Scene;

/// Per scene object, the mean world-frame position of its visible surface points (pixel centres,
/// no noise, all depths), or `None` when no pixel sees it.
///
/// Errors as [`crate::render`] for a bad camera or scene.
pub fn visible_centroids(
    scene: &Scene,
    camera: &Camera,
) -> Result<Vec<Option<[f64; 3]>>, RenderError> {
    let tr = trace(scene, camera)?;
    let w = camera.intrinsics.width as usize;
    let mut sum = vec![[0.0f64; 3]; scene.objects.len()];
    let mut count = vec![0usize; scene.objects.len()];
    for (i, hit) in tr.hits.iter().enumerate() {
        let Some(hit) = hit else { continue };
        let (o, d, _) = camera.ray((i % w) as f64 + PIXEL_CENTRE, (i / w) as f64 + PIXEL_CENTRE);
        let p = o + d * hit.t;
        let s = &mut sum[hit.object];
        s[0] += p.x;
        s[1] += p.y;
        s[2] += p.z;
        count[hit.object] += 1;
    }
    Ok(sum
        .iter()
        .zip(&count)
        .map(|(s, &n)| (n > 0).then(|| s.map(|x| x / n as f64)))
        .collect())
}
