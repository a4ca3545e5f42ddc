//! A fingerprint of a whole trial: the 64-bit FNV-1a hash of a canonical byte serialisation of
//! every field (floats by their bit patterns, images byte by byte, JSON details as text), so two
//! trials have the same fingerprint exactly when they are bit-identical (up to hash collisions).
//! The determinism contract: same inputs and seed → same fingerprint, on any thread count.

use guider_core::vision::Pose;

use crate::trial::{Trial, View};

/// FNV-1a 64 state.
struct Fnv(u64);

impl Fnv {
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 = (self.0 ^ x as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    fn i64(&mut self, v: i64) {
        self.bytes(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|&x| self.f64(x));
    }
    fn str(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.bytes(s.as_bytes());
    }
    fn pose(&mut self, p: &Pose) {
        let t = p.translation.vector;
        let q = p.rotation.quaternion().coords;
        self.f64s(&[t.x, t.y, t.z, q[0], q[1], q[2], q[3]]);
    }
    fn view(&mut self, v: &View) {
        self.i64(v.t_ns);
        self.pose(&v.camera_in_map);
        self.pose(&v.camera_in_base);
        let k = v.intrinsics;
        self.u64(k.width as u64);
        self.u64(k.height as u64);
        self.f64s(&[k.fx, k.fy, k.cx, k.cy]);
        match &v.rgb {
            Some(rgb) => {
                self.u64(1);
                self.u64(rgb.width as u64);
                self.u64(rgb.height as u64);
                rgb.data.iter().for_each(|c| self.bytes(c));
            }
            None => self.u64(0),
        }
        self.u64(v.depth.width as u64);
        self.u64(v.depth.height as u64);
        v.depth.mm.iter().for_each(|d| self.bytes(&d.to_le_bytes()));
        self.u64(v.artefacts.len() as u64);
        for a in &v.artefacts {
            self.str(&format!("{:?}", a.kind));
            self.f64s(&[a.centre[0], a.centre[1], a.radius]);
        }
    }
}

/// The trial's fingerprint.
pub fn fingerprint(t: &Trial) -> u64 {
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    h.u64(t.participant as u64);
    h.str(&t.style);
    h.str(&t.task);
    h.u64(t.seed);
    h.str(&t.world_name);
    let g = t.map.geometry;
    h.u64(g.width as u64);
    h.u64(g.height as u64);
    h.f64s(&[g.resolution, g.origin[0], g.origin[1]]);
    h.bytes(&t.map.occ.iter().map(|&v| v as u8).collect::<Vec<u8>>());
    h.u64(t.regions.len() as u64);
    for r in &t.regions {
        h.str(&r.name);
        h.f64s(&r.rect);
        h.f64s(&r.approach);
        h.str(&r.table);
    }
    h.i64(t.odom_period_ns);
    h.i64(t.tcp_period_ns);
    h.u64(t.odom.len() as u64);
    for o in &t.odom {
        h.i64(o.t_ns);
        h.f64s(&[o.x, o.y, o.yaw, o.vx_body, o.vy_body, o.wz]);
    }
    h.u64(t.tcp.len() as u64);
    for s in &t.tcp {
        h.i64(s.t_ns);
        h.f64s(&s.p_map);
        h.f64s(&s.p_base);
        h.f64s(&s.q_base);
    }
    h.pose(&t.camera_mount);
    h.u64(t.scan.len() as u64);
    t.scan.iter().for_each(|v| h.view(v));
    h.view(&t.snapshot);
    t.snapshot_labels
        .iter()
        .for_each(|l| h.bytes(&l.to_le_bytes()));
    h.u64(t.events.len() as u64);
    for e in &t.events {
        h.i64(e.t_ns);
        h.str(&e.name);
        h.str(&e.detail.to_string());
    }
    h.u64(t.truth.len() as u64);
    for c in &t.truth {
        h.i64(c.t_ns);
        h.str(&c.region);
        h.str(c.object.as_deref().unwrap_or("\u{0}"));
    }
    h.u64(t.objects.len() as u64);
    for o in &t.objects {
        h.str(&o.name);
        h.str(&o.region);
        match o.centroid_map {
            Some(c) => h.f64s(&c),
            None => h.u64(u64::MAX),
        }
        h.u64(o.visible_pixels as u64);
        h.f64s(&o.grasp_point_map);
        h.f64(o.min_width);
        h.u64(o.feasible as u64);
    }
    h.str(&format!("{:?}", t.scene));
    h.i64(t.end_ns);
    h.0
}
