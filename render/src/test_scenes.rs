//! Ready-made tabletop scenes shared by the perception tests, the `perceive` benchmark and the
//! `render_scene` example, so that all three look at the same table.

use crate::{d435i_640x480, look_at, Camera, RenderError, Scene, SceneObject};

/// Height of the table top of [`five_objects`] (m).
pub const TABLE_Z: f64 = 0.72;

/// The five-object tabletop of the perception issue: a 0.8 m × 1.0 m table at 0.72 m carrying a
/// yellow and a blue 5 cm cube, a 12 cm coffee can, a 7 cm fruit and a drill (a compound), seen
/// by a D435i-like 640×480 camera 1.45 m high, 0.73 m behind the table's near half, looking down
/// at it. Object names: `table`, `cube_yellow`, `cube_blue`, `coffee_can`, `fruit`, `drill`.
pub fn five_objects() -> Result<(Scene, Camera), RenderError> {
    let z = TABLE_Z;
    let scene = Scene::new(vec![
        SceneObject::table_top("table", [0.75, 0.0], [0.8, 1.0], z, [150, 120, 90]),
        SceneObject::cube("cube_yellow", 0.05, [0.66, -0.12, z], [230, 200, 30]),
        SceneObject::cube("cube_blue", 0.05, [0.62, -0.25, z], [40, 90, 200]),
        SceneObject::upright_can("coffee_can", 0.06, 0.15, [0.72, 0.13, z], [40, 60, 160]),
        SceneObject::sphere("fruit", 0.035, [0.58, 0.05, z], [210, 60, 40]),
        SceneObject::drill("drill", [0.85, -0.05, z], 0.4, [200, 40, 40]),
    ]);
    let cam = Camera {
        intrinsics: d435i_640x480(),
        pose: look_at([-0.05, 0.0, 1.45], [0.68, 0.0, z], [0.0, 0.0, 1.0])?,
    };
    Ok((scene, cam))
}
