//! Renders the tabletop test scene with five objects (a cube, a coffee can, a fruit, a drill, a
//! second cube) into the files `guider perceive` reads:
//! `cargo run --release --example render_scene -- OUT_DIR`, then
//! `guider perceive --rgb OUT_DIR/rgb.png --depth OUT_DIR/depth.png --camera OUT_DIR/camera.yaml --pose OUT_DIR/pose.json --out OUT_DIR/perceive`.

use std::path::PathBuf;

use guider_render::{d435i_640x480, look_at, render, Camera, DepthNoise, Scene, SceneObject};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "out/scene".into()),
    );
    std::fs::create_dir_all(&dir)?;
    let z = 0.72;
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
    let r = render(&scene, &cam, &DepthNoise::d435i(), 7)?;
    guider::io_vision::save_rgb_png(&dir.join("rgb.png"), &r.rgb)?;
    guider::io_vision::save_depth_png(&dir.join("depth.png"), &r.depth)?;
    guider::io_vision::save_camera_info(&dir.join("camera.yaml"), &cam.intrinsics, "d435i")?;
    guider::io_vision::save_pose_json(&dir.join("pose.json"), &cam.pose)?;
    println!("scene written to {}", dir.display());
    Ok(())
}
