//! guider-render: a small ray-casting RGB-D renderer for tabletop test scenes (paper §"Scene
//! Acquisition" — the depth views 𝒫_i and the first RGB frame with its raw depth — and §"Point Cloud
//! representation" — the snapshot (I, D) that is reprojected with X = (u − c_x) z / f_x,
//! Y = (v − c_y) z / f_y, Z = z).
//!
//! It serves two users: the perception tests (issue 3, item 11: render a table with a few objects,
//! run the manipulation-phase chain on the frame, compare its objects and centroids with
//! [`visible_centroids`]) and the later simulator (issue 4, item 4: the six-view scan and the first
//! RGB-D frame at each region of the warehouse), which builds [`Scene`]s from a TOML world file.
//!
//! # Model
//! - **Scene** ([`Scene`], [`SceneObject`], [`Shape`]): rigid boxes, cylinders (axis along local
//!   z), spheres and compounds of them (a drill: battery, handle, body and chuck), each object with
//!   a pose in the world (= robot base) frame, one flat colour and a kind (table or object).
//! - **Camera** ([`Camera`]): pinhole intrinsics ([`d435i_640x480`]: f = 615 px, c = (320, 240)) and
//!   the optical frame's pose (x right, y down, z forward; [`look_at`] builds one).
//! - **Geometry**: one ray per pixel through its centre (u + ½, v + ½), nearest hit over all shapes
//!   (bounding-sphere rejection first); boxes and spheres with parry3d's `RayCast`, cylinders with
//!   a closed-form test (parry's GJK cylinder cast is millimetres off near rims, see the `raycast`
//!   module). Depth is the hit's z in the optical frame (not the ray length), in mm as u16, 0 where
//!   nothing is hit.
//! - **Colour**: object colour × (k_a + k_d max(0, n · l)) for a fixed directional light
//!   ([`Lighting`]; optional cast shadows); the background colour where nothing is hit.
//! - **Depth noise and sensor faults** ([`DepthNoise`], the [`noise`] module): no reading beyond
//!   `max_range`; random drop-outs (a fraction `dropout_random` of 0–5 % of the pixels, as single
//!   pixels and square blobs of up to `dropout_blob` px); the stereo shadow, found geometrically
//!   by a second ray from each surface point to a second imager `shadow_baseline` along the
//!   optical x axis (the band beside an object on the side away from it, f · b · (1/z_f − 1/z_b)
//!   px wide); holes on the far side of depth discontinuities (`dropout_edge`); flying pixels at
//!   edges, reading a random mix of the foreground and background depths (`flying_pixel`);
//!   Gaussian error with σ(z) = σ₁ z² (σ₁ = 1 mm); quantisation to mm. Presets:
//!   [`DepthNoise::none`] (exact depth), [`DepthNoise::d435i`] (axial noise and edge holes only,
//!   the model before the faults existed, render for render) and [`DepthNoise::realsense`] (the
//!   default: d435i with 1 % drop-outs, a 50 mm shadow baseline and flying pixels). Pixel i reads
//!   its own fixed words of two ChaCha8 streams of `seed` (stream 0: edge dropout and Gaussian
//!   error; stream 1: drop-outs and flying pixels), so a render is a pure function of (scene,
//!   camera, noise, seed), whatever order or threads render the pixels.
//! - **Labels**: per pixel 0 (background) or i + 1 for `scene.objects[i]`.
//!
//! Conventions: depth is aligned to the colour camera; pixel (u, v) covers [u, u + 1) × [v, v + 1)
//! ([`PIXEL_CENTRE`] = 0.5), while guider_core's `Intrinsics::reproject` treats integer (u, v) as
//! pixel centres (OpenCV / ROS), a half-pixel offset of 0.5 z / f (0.8 mm at 1 m) between the two.
//! Speed: single-threaded, about 80 ms for a 640 × 480 frame of ten primitives in a release build
//! on this 2-core machine (95 ms with cast shadows). The stereo shadow casts one more ray per
//! pixel with a hit: measured under a load average of 9 (so slower than the figures above), a
//! 640 × 480 tabletop frame took 137-159 ms with [`DepthNoise::d435i`] and 276-355 ms with [`DepthNoise::realsense`]
//! (210-266 ms with the shadow alone).
//!
//! # Example
//! ```
//! use guider_render::*;
//! let h = 0.75;
//! let scene = Scene::new(vec![
//!     SceneObject::table_top("table", [1.0, 0.0], [0.8, 1.2], h, [150, 120, 90]),
//!     SceneObject::cube("yellow_cube", 0.05, [1.0, 0.0, h], [230, 200, 20]),
//! ]);
//! let mut k = d435i_640x480();
//! // A 64 × 48 crop around the principal point keeps the example fast.
//! (k.width, k.height, k.cx, k.cy) = (64, 48, 32.0, 24.0);
//! let camera = Camera { intrinsics: k, pose: look_at([1.0, 0.0, h + 1.0], [1.0, 0.0, h], [1.0, 0.0, 0.0])? };
//! let frame = render(&scene, &camera, &DepthNoise::d435i(), 42)?;
//! let truth = visible_centroids(&scene, &camera)?;
//! assert_eq!(frame.labels[24 * 64 + 32], 2); // the cube is at the image centre
//! assert!((truth[1].unwrap()[2] - (h + 0.05)).abs() < 1e-6); // only its top face is visible
//! # Ok::<(), RenderError>(())
//! ```

mod camera;
pub mod catalogue;
mod centroid;
mod error;
pub mod footprint;
pub mod noise;
mod pose_serde;
pub mod random_scene;
mod raycast;
mod render;
mod scene;
pub mod test_scenes;

#[cfg(test)]
mod tests;

pub use camera::{d435i_640x480, look_at, Camera, MAX_IMAGE_SIDE, MAX_PIXELS, PIXEL_CENTRE};
pub use catalogue::{CatalogueObject, ObjectClass, PhysicalTruth, CLASSES};
pub use centroid::{surface_centroids, visible_centroids};
pub use error::RenderError;
pub use footprint::Footprint;
pub use noise::{DepthNoise, PARAMS};
pub use render::{render, Rendered, MAX_RAY_LENGTH};
pub use scene::{
    CompoundPart, Lighting, ObjectKind, Scene, SceneObject, Shape, DEFAULT_BACKGROUND,
    MAX_COMPOUND_DEPTH, MAX_COORDINATE, MAX_DIMENSION, TABLE_THICKNESS,
};

/// Re-exported so that users need not depend on guider-core for the image types.
pub use guider_core::vision::{DepthImage, Intrinsics, Pose, RgbImage};
