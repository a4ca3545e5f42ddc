//! Ground-truth visible centroids: what the perception chain's object centroids (paper
//! §"Plane Removal and Clustering", computed from the reprojected points of §"Point Cloud
//! representation") should come out as.
//!
//! Two means over the surface an object shows the camera, from a noise-free render (one ray per
//! pixel centre, nearest hit):
//! - [`visible_centroids`]: the per-pixel mean, which weights a surface by its *image* area, as a
//!   centroid of the reprojected depth pixels does;
//! - [`surface_centroids`]: the mean over the visible *surface area*, each pixel's hit weighted by
//!   the area of surface it covers, `A = Ω t² / |n · d|` with the pixel's solid angle
//!   `Ω = d_z³ / (f_x f_y)` (d the unit ray, d_z its optical-axis component, t the hit distance,
//!   n the surface normal). This is what the paper's cluster centroid
//!   `c_k = (1/|C_k|) Σ p` estimates once the cloud is down-sampled by a voxel grid (one point per
//!   voxel of surface, whatever its slant), so it is the perception benchmark's centroid truth.
//!   A side face seen at a grazing angle covers few pixels but much surface; the two means differ
//!   by 1-3 cm on a tall box seen from 60° elevation.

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

/// Smallest |n · d| used in the surface-area weight (≈ 87° from the normal), so that a surface
/// seen edge-on cannot give one pixel an unbounded weight.
const MIN_COS: f64 = 0.05;

/// Per scene object, the area-weighted mean world-frame position of its visible surface (see the
/// module doc), or `None` when no pixel sees it.
///
/// Errors as [`crate::render`] for a bad camera or scene.
pub fn surface_centroids(
    scene: &Scene,
    camera: &Camera,
) -> Result<Vec<Option<[f64; 3]>>, RenderError> {
    let tr = trace(scene, camera)?;
    let k = &camera.intrinsics;
    let w = k.width as usize;
    let mut sum = vec![[0.0f64; 3]; scene.objects.len()];
    let mut weight = vec![0.0f64; scene.objects.len()];
    for (i, hit) in tr.hits.iter().enumerate() {
        let Some(hit) = hit else { continue };
        let (o, d, dz) = camera.ray((i % w) as f64 + PIXEL_CENTRE, (i / w) as f64 + PIXEL_CENTRE);
        let p = o + d * hit.t;
        let cos = hit.normal.dot(&d).abs().max(MIN_COS);
        let a = dz.powi(3) / (k.fx * k.fy) * hit.t * hit.t / cos;
        let s = &mut sum[hit.object];
        s[0] += a * p.x;
        s[1] += a * p.y;
        s[2] += a * p.z;
        weight[hit.object] += a;
    }
    Ok(sum
        .iter()
        .zip(&weight)
        .map(|(s, &a)| (a > 0.0).then(|| s.map(|x| x / a)))
        .collect())
}
