//! Sensing at arrival: six views over the 35 s scan, the snapshot with its raw depth, D435i-like
//! intrinsics, artefacts, and ground-truth centroids that match the depth image.

use guider_render::{d435i_640x480, ObjectKind};
use guider_sim::{defaults, simulate, Style};

use crate::common::{study, world, SEED};

#[test]
fn six_views_over_the_scan() {
    for t in study() {
        let id = format!("P{} {}", t.participant, t.task);
        let (s0, s1) = (
            t.event("scan_start").unwrap().t_ns,
            t.event("scan_end").unwrap().t_ns,
        );
        assert_eq!(t.scan.len(), 6, "{id}");
        for (i, v) in t.scan.iter().enumerate() {
            // View i at scan_start + 35 s · (i + ½) / 6.
            let want = s0 + (35e9 * (i as f64 + 0.5) / 6.0).round() as i64;
            assert_eq!(v.t_ns, want, "{id}");
            assert!(v.t_ns > s0 && v.t_ns < s1);
            assert!(v.rgb.is_none());
            assert_eq!((v.depth.width, v.depth.height), (80, 60));
            // The camera stays with the base: camera_in_map = rest ∘ camera_in_base.
            let rest = t.odom.last().unwrap();
            let base = guider_sim::Pose2::new(rest.x, rest.y, rest.yaw).to_pose();
            let diff = (base * v.camera_in_base).inverse() * v.camera_in_map;
            assert!(
                diff.translation.vector.norm() < 1e-9 && diff.rotation.angle() < 1e-9,
                "{id}"
            );
        }
        assert_eq!(t.snapshot.t_ns, t.scan[0].t_ns);
        assert_eq!(t.snapshot.depth, t.scan[0].depth);
        assert!(t.snapshot.rgb.is_some());
        assert_eq!(t.camera_mount, t.scan[0].camera_in_base);
        // Different views see the table from different places: different depth images.
        assert_ne!(t.scan[1].depth, t.scan[2].depth, "{id}");
    }
}

/// Full-resolution rendering of one trial (slow: about 3 s in a debug build, the renders
/// dominate).
#[test]
fn full_resolution_trial_slow() {
    let style = Style::participant(2, SEED).unwrap();
    let t = simulate(world(), &defaults::task("T5").unwrap(), &style, 2, SEED).unwrap();
    let k = t.snapshot.intrinsics;
    assert_eq!(k, d435i_640x480());
    let rgb = t.snapshot.rgb.as_ref().unwrap();
    assert_eq!(
        (rgb.width, rgb.height, rgb.data.len()),
        (640, 480, 640 * 480)
    );
    assert_eq!(t.snapshot_labels.len(), 640 * 480);
    // The coffee can and the fruit are in view, each with its visible centroid.
    for name in ["coffee_can", "fruit"] {
        let o = t.objects.iter().find(|o| o.name == name).unwrap();
        assert!(o.visible_pixels > 500, "{name}: {}", o.visible_pixels);
        let c = o.centroid_map.unwrap();
        // The raw depth at the centroid's pixel reads the visible surface in front of the
        // centroid: nearer than it by less than the object's width (the centroid of a curved
        // surface lies inside the object), never more than the noise farther.
        let p_cam = t.snapshot.camera_in_map.inverse() * nalgebra::Point3::from(c);
        let [u, v] = k.project([p_cam.x, p_cam.y, p_cam.z]).unwrap();
        let (u, v) = (u.floor() as u32, v.floor() as u32);
        let z = t
            .snapshot
            .depth
            .metres(u, v)
            .expect("a reading at the centroid");
        assert!(
            z < p_cam.z + 0.005 && z > p_cam.z - o.min_width,
            "{name}: depth {z} vs centroid {}",
            p_cam.z
        );
    }
    // The table fills the middle of the image; the floor is seen only beyond the 2 m depth band
    // of the perception chain (or not at all).
    let floor = t.scene.index_of("floor").unwrap() as u16 + 1;
    assert_eq!(t.scene.objects[floor as usize - 1].kind, ObjectKind::Table);
    let near_floor = t
        .snapshot_labels
        .iter()
        .zip(&t.snapshot.depth.mm)
        .filter(|(&l, &d)| l == floor && d > 0 && d <= 2000)
        .count();
    assert!(
        near_floor < 640 * 480 / 100,
        "{near_floor} floor pixels within 2 m"
    );
    // The table top is the largest thing in view, and reads depth where it is seen.
    let table: Vec<usize> = (0..t.snapshot_labels.len())
        .filter(|&i| t.snapshot_labels[i] == 1)
        .collect();
    assert!(table.len() > 640 * 480 * 2 / 5, "{}", table.len());
    let read = table
        .iter()
        .filter(|&&i| t.snapshot.depth.mm[i] > 0)
        .count();
    assert!(
        read as f64 > 0.95 * table.len() as f64,
        "{read} of {}",
        table.len()
    );
    // Artefacts appear in some views and are recorded.
    let n: usize = t.scan.iter().map(|v| v.artefacts.len()).sum();
    assert!(n >= 1);
    let missing = t
        .scan
        .iter()
        .map(|v| v.depth.mm.iter().filter(|&&d| d == 0).count())
        .sum::<usize>();
    assert!(missing > 0);
}
