//! Observations: timestamped input streams and the static scene context.

use crate::perception::SnapshotRef;

/// The longest run accepted, in ticks (at Δt = 4 ms, about 46 days).
pub const MAX_TICKS: u64 = 1_000_000_000;

/// One base odometry sample in the map frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdomSample {
    /// Time (integer nanoseconds).
    pub t_ns: i64,
    /// Position x (m).
    pub x: f64,
    /// Position y (m).
    pub y: f64,
    /// Velocity v_x (m/s).
    pub vx: f64,
    /// Velocity v_y (m/s).
    pub vy: f64,
    /// Heading (yaw, rad from the map's +x axis), when the source gives one (recordings do; the
    /// odometry CSV may not). The Synergy Map does not use it; baselines such as BOIR do.
    pub yaw: Option<f64>,
}

/// One tool-centre-point sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TcpSample {
    /// Time (integer nanoseconds).
    pub t_ns: i64,
    /// Position (m).
    pub p: [f64; 3],
}

/// An object hypothesis handed to the manipulation layer.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectSpec {
    /// Identifier.
    pub id: String,
    /// Centroid c_i (m), in the frame of the TCP stream.
    pub centroid: [f64; 3],
    /// Initial probability p_i(0) = g_i, in `[0, 1]`.
    pub p0: f64,
}

/// The timestamped input streams of one run, each sorted by time (checked by [`Streams::new`]).
#[derive(Debug, Clone, Default)]
pub struct Streams {
    odom: Vec<OdomSample>,
    tcp: Vec<TcpSample>,
    snapshots: Vec<SnapshotRef>,
}

impl Streams {
    /// Builds the streams, checking that each is in non-decreasing time order.
    pub fn new(odom: Vec<OdomSample>, tcp: Vec<TcpSample>) -> Result<Self, String> {
        if let Some(i) = odom.windows(2).position(|w| w[1].t_ns < w[0].t_ns) {
            return Err(format!("odometry sample {} goes back in time", i + 1));
        }
        if let Some(i) = tcp.windows(2).position(|w| w[1].t_ns < w[0].t_ns) {
            return Err(format!("TCP sample {} goes back in time", i + 1));
        }
        Ok(Self {
            odom,
            tcp,
            snapshots: Vec::new(),
        })
    }
    /// Adds RGB-D snapshots, which must be in non-decreasing time order.
    pub fn with_snapshots(mut self, snapshots: Vec<SnapshotRef>) -> Result<Self, String> {
        if let Some(i) = snapshots.windows(2).position(|w| w[1].t_ns < w[0].t_ns) {
            return Err(format!("snapshot {} goes back in time", i + 1));
        }
        self.snapshots = snapshots;
        Ok(self)
    }
    /// Snapshots.
    pub fn snapshots(&self) -> &[SnapshotRef] {
        &self.snapshots
    }
    /// Odometry samples.
    pub fn odom(&self) -> &[OdomSample] {
        &self.odom
    }
    /// TCP samples.
    pub fn tcp(&self) -> &[TcpSample] {
        &self.tcp
    }
    /// The number of base ticks of Δt = `dt_ns` a run over these streams takes: enough to reach
    /// the last sample (rounded up, so a sample between two ticks is consumed), at most
    /// [`MAX_TICKS`].
    pub fn tick_count(&self, dt_ns: i64) -> Result<u64, String> {
        let Some((t0, t1)) = self.span() else {
            return Ok(0);
        };
        let span = t1.checked_sub(t0).ok_or_else(|| {
            "the samples span more time than fits in 64-bit nanoseconds".to_string()
        })?;
        let n = (span / dt_ns + i64::from(span % dt_ns != 0)) as u64 + 1;
        if n > MAX_TICKS {
            return Err(format!(
                "the samples span {} s, {n} ticks of {} s; at most {MAX_TICKS} ticks are run (check the time column)",
                span as f64 / 1e9,
                dt_ns as f64 / 1e9
            ));
        }
        Ok(n)
    }

    /// First and last sample time over all streams.
    pub fn span(&self) -> Option<(i64, i64)> {
        let firsts = [
            self.odom.first().map(|s| s.t_ns),
            self.tcp.first().map(|s| s.t_ns),
            self.snapshots.first().map(|s| s.t_ns),
        ];
        let lasts = [
            self.odom.last().map(|s| s.t_ns),
            self.tcp.last().map(|s| s.t_ns),
            self.snapshots.last().map(|s| s.t_ns),
        ];
        let t0 = firsts.iter().flatten().min().copied()?;
        let t1 = lasts.iter().flatten().max().copied()?;
        Some((t0, t1))
    }
}

/// What the stages see at one tick.
#[derive(Debug, Clone, Default)]
pub struct Observations {
    /// The latest odometry sample at or before this tick.
    pub odom: Option<OdomSample>,
    /// Whether at least one odometry sample arrived since the previous tick.
    pub odom_new: bool,
    /// The TCP position linearly interpolated to this tick (`None` outside the TCP stream).
    pub tcp: Option<TcpSample>,
    /// The latest RGB-D snapshot at or before this tick.
    pub snapshot: Option<SnapshotRef>,
    /// Whether a snapshot arrived since the previous tick.
    pub snapshot_new: bool,
}
