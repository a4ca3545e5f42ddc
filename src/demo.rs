//! A small built-in scene for the main job on defaults and for the end-to-end tests: a warehouse
//! occupancy grid with four tables (landmarks L1-L4), base drives toward them, and a reach to one
//! of three objects. Everything here is deterministic (no random numbers).

use std::path::{Path, PathBuf};

use guider_core::{GridGeometry, ObjectSpec, OccupancyGrid, OdomSample, TcpSample};

/// A table the operator may drive to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landmark {
    /// Name (`L1` ...).
    pub name: &'static str,
    /// Table centre (m, map frame).
    pub centre: [f64; 2],
    /// Table half-sizes (m).
    pub half: [f64; 2],
}

/// The four tables of [`warehouse`].
pub const LANDMARKS: [Landmark; 4] = [
    Landmark {
        name: "L1",
        centre: [7.0, 6.0],
        half: [0.5, 0.3],
    },
    Landmark {
        name: "L2",
        centre: [7.0, -6.0],
        half: [0.5, 0.3],
    },
    Landmark {
        name: "L3",
        centre: [-7.0, 6.0],
        half: [0.5, 0.3],
    },
    Landmark {
        name: "L4",
        centre: [-7.0, -6.0],
        half: [0.5, 0.3],
    },
];

/// A 24 m × 24 m warehouse at 5 cm (480 × 480 cells, origin (−12, −12)): outer walls, two shelf
/// rows (long occupied components, so walls), four tables (small components, so objects) and an
/// unknown patch in one corner.
pub fn warehouse() -> OccupancyGrid {
    let geometry = GridGeometry {
        width: 480,
        height: 480,
        resolution: 0.05,
        origin: [-12.0, -12.0],
    };
    let mut occ = vec![0i8; geometry.len()];
    let mut fill = |x0: f64, y0: f64, x1: f64, y1: f64, v: i8| {
        for (cell, o) in occ.iter_mut().enumerate() {
            let [x, y] = geometry.centre(cell);
            if x >= x0 && x <= x1 && y >= y0 && y <= y1 {
                *o = v;
            }
        }
    };
    fill(-12.0, -12.0, 12.0, -11.8, 1);
    fill(-12.0, 11.8, 12.0, 12.0, 1);
    fill(-12.0, -12.0, -11.8, 12.0, 1);
    fill(11.8, -12.0, 12.0, 12.0, 1);
    fill(-4.0, 9.0, 4.0, 9.6, 1); // shelf rows
    fill(-4.0, -9.6, 4.0, -9.0, 1);
    fill(-11.8, -11.8, -10.0, -10.0, -1); // unknown corner
    for l in LANDMARKS {
        fill(
            l.centre[0] - l.half[0],
            l.centre[1] - l.half[1],
            l.centre[0] + l.half[0],
            l.centre[1] + l.half[1],
            1,
        );
    }
    OccupancyGrid { geometry, occ }
}

/// Writes a grid as a map_server map (`<stem>.yaml` + `<stem>.png`), returning the YAML path.
pub fn write_map(dir: &Path, stem: &str, grid: &OccupancyGrid) -> std::io::Result<PathBuf> {
    let g = grid.geometry;
    let mut img = image::GrayImage::new(g.width as u32, g.height as u32);
    for row in 0..g.height {
        for col in 0..g.width {
            let v = match grid.occ[row * g.width + col] {
                1 => 0u8,
                0 => 254,
                _ => 205,
            };
            img.put_pixel(col as u32, (g.height - 1 - row) as u32, image::Luma([v]));
        }
    }
    let png = dir.join(format!("{stem}.png"));
    guider_bag::atomic::save_png(&png, &img)?;
    let yaml = dir.join(format!("{stem}.yaml"));
    guider_bag::atomic::write(
        &yaml,
        format!(
            "image: {stem}.png\nmode: trinary\nresolution: {}\norigin: [{}, {}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            g.resolution, g.origin[0], g.origin[1]
        ),
    )?;
    Ok(yaml)
}

/// A drive through `waypoints` at cruise `speed` (m/s) with a linear speed ramp of `ramp` s at
/// the start and end of the whole drive, sampled at `hz`. Velocities are the exact path velocity.
pub fn drive(waypoints: &[[f64; 2]], speed: f64, ramp: f64, hz: f64) -> Vec<OdomSample> {
    let seg: Vec<f64> = waypoints
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .collect();
    let total: f64 = seg.iter().sum();
    // Trapezoidal speed profile over arc length s: accelerate over `ramp` s, cruise, decelerate.
    let accel = speed / ramp;
    let s_ramp = 0.5 * speed * ramp;
    let (t_ramp, cruise) = if 2.0 * s_ramp <= total {
        (ramp, (total - 2.0 * s_ramp) / speed)
    } else {
        ((total / accel).sqrt(), 0.0)
    };
    let v_peak = accel * t_ramp;
    let t_total = 2.0 * t_ramp + cruise;
    let n = (t_total * hz).floor() as usize;
    let mut out = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 / hz;
        let (s, v) = if t < t_ramp {
            (0.5 * accel * t * t, accel * t)
        } else if t < t_ramp + cruise {
            (
                0.5 * accel * t_ramp * t_ramp + v_peak * (t - t_ramp),
                v_peak,
            )
        } else {
            let td = (t_total - t).max(0.0);
            (total - 0.5 * accel * td * td, accel * td)
        };
        let (mut i, mut s_left) = (0, s.min(total));
        while i + 1 < seg.len() && s_left > seg[i] {
            s_left -= seg[i];
            i += 1;
        }
        let (a, b) = (waypoints[i], waypoints[i + 1]);
        let dir = [
            (b[0] - a[0]) / seg[i].max(1e-12),
            (b[1] - a[1]) / seg[i].max(1e-12),
        ];
        out.push(OdomSample {
            t_ns: (t * 1e9).round() as i64,
            x: a[0] + dir[0] * s_left,
            y: a[1] + dir[1] * s_left,
            vx: dir[0] * v,
            vy: dir[1] * v,
            yaw: None,
        });
    }
    out
}

/// The point 1.2 m short of a landmark's centre on the way from `from`.
pub fn approach_point(from: [f64; 2], l: &Landmark) -> [f64; 2] {
    let (dx, dy) = (l.centre[0] - from[0], l.centre[1] - from[1]);
    let d = dx.hypot(dy);
    [l.centre[0] - dx / d * 1.2, l.centre[1] - dy / d * 1.2]
}

/// Writes odometry as `t,x,y,vx,vy`.
pub fn write_odom(path: &Path, odom: &[OdomSample]) -> std::io::Result<()> {
    let mut s = String::from("t,x,y,vx,vy\n");
    for o in odom {
        s += &format!(
            "{},{},{},{},{}\n",
            o.t_ns as f64 / 1e9,
            o.x,
            o.y,
            o.vx,
            o.vy
        );
    }
    guider_bag::atomic::write(path, s)
}

/// Three objects on a table in the base frame: two salient, one with minimal evidence.
pub fn table_objects() -> Vec<ObjectSpec> {
    vec![
        ObjectSpec {
            id: "cube_blue_left".into(),
            centroid: [0.60, -0.15, 0.05],
            p0: 0.62,
        },
        ObjectSpec {
            id: "cube_yellow".into(),
            centroid: [0.60, 0.00, 0.05],
            p0: 0.58,
        },
        ObjectSpec {
            id: "marker".into(),
            centroid: [0.60, 0.15, 0.05],
            p0: 0.03,
        },
    ]
}

/// A minimum-jerk reach at 250 Hz from `start` to `goal` over `duration` s, holding `hold` s.
pub fn reach(start: [f64; 3], goal: [f64; 3], duration: f64, hold: f64) -> Vec<TcpSample> {
    let dt_ns = 4_000_000i64;
    let n = ((duration + hold) * 250.0).round() as i64;
    (0..=n)
        .map(|k| {
            let t = (k * dt_ns) as f64 / 1e9;
            let tau = (t / duration).min(1.0);
            let s = 10.0 * tau.powi(3) - 15.0 * tau.powi(4) + 6.0 * tau.powi(5);
            TcpSample {
                t_ns: k * dt_ns,
                p: [0, 1, 2].map(|i| start[i] + s * (goal[i] - start[i])),
            }
        })
        .collect()
}

/// Writes TCP samples as `t,x,y,z`.
pub fn write_tcp(path: &Path, tcp: &[TcpSample]) -> std::io::Result<()> {
    let mut s = String::from("t,x,y,z\n");
    for p in tcp {
        s += &format!("{},{},{},{}\n", p.t_ns as f64 / 1e9, p.p[0], p.p[1], p.p[2]);
    }
    guider_bag::atomic::write(path, s)
}

/// Writes objects as `OBJECTS.json`.
pub fn write_objects(path: &Path, objects: &[ObjectSpec]) -> std::io::Result<()> {
    let v: Vec<serde_json::Value> = objects
        .iter()
        .map(|o| serde_json::json!({"id": o.id, "centroid": o.centroid, "p0": o.p0}))
        .collect();
    guider_bag::atomic::write(
        path,
        serde_json::to_string_pretty(&v).map_err(std::io::Error::other)?,
    )
}
