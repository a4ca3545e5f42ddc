//! The bad-input corpus (issue 17, item 5): every `tests/bad_inputs/*.toml` manifest lists bad
//! inputs, one `[[case]]` each, with the exit code and a fragment of the one-line message that
//! `guider` must answer with. One test runs every case through the real binary, in parallel, and
//! reports every failing case at once.
//!
//! A case:
//!
//! ```toml
//! [[case]]
//! name = "nan-x"                          # unique within its manifest
//! args = ["nav", "--map", "{demo}/warehouse.yaml", "--odom", "{dir}/odom.csv", "--out", "{out}"]
//! files = { "odom.csv" = "t,x,y,vx,vy\n0,NaN,0,0,0\n" }   # written into {dir}, placeholders filled
//! derive = { "map.png" = { from = "{demo}/warehouse.png", truncate = 100 } }  # a mutated copy
//! dirs = ["views"]                        # empty folders made in {dir}
//! exit = 2                                # the default
//! message = "odom.csv:2"                  # the error line (or, with exit 0, a warning) contains it
//!                                         # (or every fragment of a list: ["odom.csv:2", "`x`"])
//! clap = true                             # clap's own message: usage lines may follow the error
//!                                         # line, and the fragments may be in them
//! pending = "why guider is wrong today"   # skipped, counted and listed: a bug to fix
//! ```
//!
//! `args` may be left out when the manifest's `[defaults] args` fits. Placeholders (in `args`,
//! in file texts and in `derive.from`): `{dir}` the case's folder (also the working directory),
//! `{out}` = `{dir}/out`, `{root}` the repository, and fixtures made once per run: `{demo}`
//! (`guider demo`'s inputs: warehouse map, odometry, TCP, objects), `{scene}` (one rendered
//! tabletop scene: rgb.png, depth.png, camera.yaml, pose.json), `{views}` (that scene as scan
//! view 0), `{trial}` (a short simulated trial, P1_T1.mcap) and `{trials}` (a folder holding it).
//!
//! `derive` mutations, applied in this order: `trial` (the fixture trial, changed by a named
//! mutation, see [`mutate_trial`], instead of `from`), `replace = [old, new]` (bytes, first
//! occurrence), `truncate = N` (keep N bytes), `cut_tail = N` (drop the last N bytes), `flip`
//! (offsets whose byte is inverted; negative counts from the end), `append`. `png` makes a
//! synthetic image instead: `{ png = "gray16" | "gray8" | "rgb8" | "rgba8" | "gray16alpha",
//! width, height, value }`.
//!
//! Each case must: end within 20 s, not be killed by a signal, print no "panicked", exit with
//! `exit`, and on a non-zero exit print exactly one `error:` line, the last line of stderr, with
//! only `warning:` lines before it (clap's usage lines after it when `clap = true`), containing
//! `message`. `GUIDER_BAD_INPUTS_PENDING=1` also runs the pending cases and lists those that
//! pass (ready to un-pend); `GUIDER_BAD_INPUTS=a,b` runs only the cases whose `manifest/name`
//! contains `a` or `b`;
//! `GUIDER_BAD_INPUTS_SHOW=1` prints what each case answered (with `--nocapture`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use serde::Deserialize;

/// The longest a case may run before it is killed and counted as a hang.
const TIME_LIMIT: Duration = Duration::from_secs(20);
/// The fewest cases the corpus holds (issue 17, item 5).
const MIN_CASES: usize = 200;
/// Every command of `guider --help`: the corpus has at least one case for each.
const COMMANDS: [&str; 16] = [
    "demo",
    "nav",
    "eef",
    "scan",
    "perceive",
    "perception-bench",
    "simulate",
    "replay",
    "evaluate",
    "ablate",
    "study",
    "inspect",
    "check",
    "plugins",
    "config",
    "train-forecaster",
];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    #[serde(default)]
    defaults: Defaults,
    case: Vec<Case>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct Defaults {
    args: Option<Vec<String>>,
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    args: Option<Vec<String>>,
    #[serde(default)]
    files: BTreeMap<String, String>,
    #[serde(default)]
    derive: BTreeMap<String, Derive>,
    #[serde(default)]
    dirs: Vec<String>,
    #[serde(default = "exit_two")]
    exit: i32,
    message: Fragments,
    #[serde(default)]
    clap: bool,
    pending: Option<String>,
}

/// One fragment of the expected message, or several that must all appear.
#[derive(Deserialize, Clone)]
#[serde(untagged)]
enum Fragments {
    One(String),
    All(Vec<String>),
}

impl Fragments {
    fn list(&self) -> Vec<&str> {
        match self {
            Fragments::One(s) => vec![s],
            Fragments::All(v) => v.iter().map(String::as_str).collect(),
        }
    }
}

fn exit_two() -> i32 {
    2
}

#[derive(Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
struct Derive {
    from: Option<String>,
    trial: Option<String>,
    png: Option<String>,
    width: Option<u32>,
    height: Option<u32>,
    value: Option<u16>,
    replace: Option<[String; 2]>,
    truncate: Option<usize>,
    cut_tail: Option<usize>,
    #[serde(default)]
    flip: Vec<i64>,
    append: Option<String>,
}

/// Inputs made once per test run, shared by the cases (read only) and by `mcap_flips`.
pub struct Fixtures {
    /// The folder holding them.
    pub dir: PathBuf,
    /// The short simulated trial, `dir/trials/P1_T1.mcap`.
    pub trial_path: PathBuf,
    trial: guider_sim::Trial,
}

/// Runs `guider args` in `cwd`, killing it after [`TIME_LIMIT`]: the exit code (`None` when a
/// signal ended it or it was killed), stdout, stderr and whether it was killed.
pub fn run_guider(args: &[String], cwd: &Path) -> (Option<i32>, String, String, bool) {
    let logs = tempfile::tempdir().expect("temp dir");
    let out_path = logs.path().join("stdout");
    let err_path = logs.path().join("stderr");
    let mut child = Command::new(env!("CARGO_BIN_EXE_guider"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .expect("run guider");
    let start = Instant::now();
    let (status, killed) = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break (s, false);
        }
        if start.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            break (child.wait().unwrap(), true);
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let read =
        |p: &Path| String::from_utf8_lossy(&std::fs::read(p).unwrap_or_default()).into_owned();
    (status.code(), read(&out_path), read(&err_path), killed)
}

/// What is wrong with one run's result: `None` when it ended within the limit, without a panic or
/// a signal, with exit code `exit` and (exit ≠ 0) one `error:` line containing `message` as the
/// last line of stderr after `warning:` lines only (with `clap`, clap's usage lines may follow and
/// the fragments may be in them).
pub fn judge(
    result: &(Option<i32>, String, String, bool),
    exit: i32,
    message: &[String],
    clap: bool,
) -> Option<String> {
    let (code, _, stderr, killed) = result;
    if *killed {
        return Some(format!("no answer within {} s", TIME_LIMIT.as_secs()));
    }
    let Some(code) = code else {
        return Some(format!("killed by a signal; stderr: {}", brief(stderr)));
    };
    if stderr.contains("panicked") {
        return Some(format!("panicked: {}", brief(stderr)));
    }
    if *code != exit {
        return Some(format!(
            "exit {code}, expected {exit}; stderr: {}",
            brief(stderr)
        ));
    }
    if exit == 0 {
        return message
            .iter()
            .find(|m| !stderr.contains(m.as_str()))
            .map(|m| format!("stderr lacks `{m}`: {}", brief(stderr)));
    }
    let lines: Vec<&str> = stderr.lines().collect();
    let errors: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].starts_with("error:"))
        .collect();
    let [e] = errors[..] else {
        return Some(format!(
            "{} `error:` lines, expected one: {}",
            errors.len(),
            brief(stderr)
        ));
    };
    if let Some(l) = lines[..e].iter().find(|l| !l.starts_with("warning: ")) {
        return Some(format!("a line before the error is no warning: {l:?}"));
    }
    if !clap && e + 1 != lines.len() {
        return Some(format!("lines after the error: {}", brief(stderr)));
    }
    // clap's message is the error line and the usage lines after it.
    let said = if clap {
        lines[e..].join("\n")
    } else {
        lines[e].to_string()
    };
    message
        .iter()
        .find(|m| !said.contains(m.as_str()))
        .map(|m| format!("`{}` lacks `{m}`", brief(&said)))
}

fn brief(s: &str) -> String {
    let s = s.trim_end().replace('\n', " ⏎ ");
    match s.char_indices().nth(400) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s,
    }
}

/// The fixtures, made on first use.
pub fn fixtures() -> &'static Fixtures {
    static F: OnceLock<Fixtures> = OnceLock::new();
    F.get_or_init(make_fixtures)
}

fn make_fixtures() -> Fixtures {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bad_inputs_fixtures");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let ok = |args: &[&str]| {
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        let r = run_guider(&args, &dir);
        assert_eq!(r.0, Some(0), "fixture `guider {}`: {}", args.join(" "), r.2);
    };
    ok(&["demo", "--out", "demo"]);
    ok(&["perception-bench", "--scenes", "1", "--out", "bench"]);
    let scene = dir.join("bench/scenes/s0000");
    std::fs::create_dir_all(dir.join("views")).unwrap();
    for (from, to) in [
        ("depth.png", "view_0_depth.png"),
        ("camera.yaml", "view_0_camera.yaml"),
        ("pose.json", "view_0_pose.json"),
    ] {
        std::fs::copy(scene.join(from), dir.join("views").join(to)).unwrap();
    }
    let world = guider_sim::defaults::warehouse().unwrap();
    let task = guider_sim::defaults::task("T1").unwrap();
    let cfg = guider_sim::SimConfig {
        image_downscale: 4,
        ..Default::default()
    };
    let style = guider_sim::Style::participant(1, 0).unwrap();
    let trial = guider_sim::simulate_with(&world, &task, &style, 1, 0, &cfg).unwrap();
    std::fs::create_dir_all(dir.join("trials")).unwrap();
    let trial_path = dir.join("trials/P1_T1.mcap");
    guider::record::write_trial(&trial, &trial_path).unwrap();
    Fixtures {
        dir,
        trial_path,
        trial,
    }
}

/// The named changes of the fixture trial that `derive = { trial = "..." }` writes.
fn mutate_trial(t: &mut guider_sim::Trial, name: &str) {
    let event = |t: &guider_sim::Trial, n: &str| {
        t.events
            .iter()
            .position(|e| e.name == n)
            .unwrap_or_else(|| panic!("the fixture trial has no `{n}` event"))
    };
    match name {
        // The ground truth names an object the scene does not hold.
        "labels-unknown-object" => {
            for c in &mut t.truth {
                if c.object.is_some() {
                    c.object = Some("ghost_cube".into());
                }
            }
        }
        // The ground truth names a region the world does not have.
        "labels-unknown-region" => {
            for c in &mut t.truth {
                c.region = "R9".into();
            }
        }
        // `scan_end` before `scan_start`.
        "scan-end-before-start" => {
            let (s, e) = (event(t, "scan_start"), event(t, "scan_end"));
            let (ts, te) = (t.events[s].t_ns, t.events[e].t_ns);
            t.events[s].t_ns = te;
            t.events[e].t_ns = ts;
        }
        // The grasp command comes before the base reaches the table.
        "grasp-before-arrival" => {
            let g = event(t, "grasp_command");
            let first = t.events.iter().map(|e| e.t_ns).min().unwrap();
            t.events[g].t_ns = first - 1_000_000_000;
        }
        // Two odometry samples an hour apart in the middle of the trial.
        "odom-hour-gap" => {
            let n = t.odom.len();
            for o in &mut t.odom[n / 2..] {
                o.t_ns += 3_600_000_000_000;
            }
        }
        // Positions of 1e300 m in the odometry.
        "odom-1e300" => {
            let n = t.odom.len();
            t.odom[n / 2].x = 1e300;
        }
        // A TCP position that is NaN.
        "tcp-nan" => {
            let n = t.tcp.len();
            t.tcp[n / 2].p_map[0] = f64::NAN;
            t.tcp[n / 2].p_base[0] = f64::NAN;
        }
        // No TCP samples at all.
        "no-tcp" => t.tcp.clear(),
        // No odometry at all.
        "no-odom" => t.odom.clear(),
        // No events (no scan_end, no grasp command).
        "no-events" => t.events.clear(),
        // No ground truth objects.
        "no-objects" => t.objects.clear(),
        // Map resolution 0.
        "map-resolution-zero" => t.map.geometry.resolution = 0.0,
        other => panic!("no trial mutation `{other}`"),
    }
}

fn fill(text: &str, dir: &Path) -> String {
    let f = fixtures();
    let p = |p: &Path| p.to_str().unwrap().to_string();
    text.replace("{dir}", &p(dir))
        .replace("{out}", &p(&dir.join("out")))
        .replace("{root}", &p(&crate::root()))
        .replace("{demo}", &p(&f.dir.join("demo/inputs")))
        .replace("{scene}", &p(&f.dir.join("bench/scenes/s0000")))
        .replace("{views}", &p(&f.dir.join("views")))
        .replace("{trials}", &p(&f.dir.join("trials")))
        .replace("{trial}", &p(&f.trial_path))
}

fn derived(d: &Derive, dir: &Path) -> Vec<u8> {
    let mut bytes = if let Some(kind) = &d.png {
        synthetic_png(kind, d.width.unwrap_or(4), d.height.unwrap_or(4), d.value)
    } else if let Some(m) = &d.trial {
        let mut t = fixtures().trial.clone();
        mutate_trial(&mut t, m);
        let p = dir.join(".trial.mcap");
        guider::record::write_trial(&t, &p).unwrap();
        let b = std::fs::read(&p).unwrap();
        std::fs::remove_file(&p).unwrap();
        b
    } else {
        let from = fill(
            d.from
                .as_deref()
                .expect("derive needs `from`, `trial` or `png`"),
            dir,
        );
        std::fs::read(&from).unwrap_or_else(|e| panic!("derive from {from}: {e}"))
    };
    if let Some([old, new]) = &d.replace {
        let old = fill(old, dir).into_bytes();
        let i = bytes
            .windows(old.len())
            .position(|w| w == old)
            .unwrap_or_else(|| panic!("derive: no `{}` to replace", String::from_utf8_lossy(&old)));
        bytes.splice(i..i + old.len(), fill(new, dir).into_bytes());
    }
    if let Some(n) = d.truncate {
        bytes.truncate(n);
    }
    if let Some(n) = d.cut_tail {
        bytes.truncate(bytes.len().saturating_sub(n));
    }
    for &o in &d.flip {
        let i = if o < 0 {
            bytes.len() - o.unsigned_abs() as usize
        } else {
            o as usize
        };
        bytes[i] = !bytes[i];
    }
    if let Some(a) = &d.append {
        bytes.extend_from_slice(fill(a, dir).as_bytes());
    }
    bytes
}

fn synthetic_png(kind: &str, w: u32, h: u32, value: Option<u16>) -> Vec<u8> {
    use image::{DynamicImage, ImageBuffer, ImageFormat};
    let v = value.unwrap_or(1000);
    let img = match kind {
        "gray16" => DynamicImage::ImageLuma16(ImageBuffer::from_pixel(w, h, image::Luma([v]))),
        "gray8" => DynamicImage::ImageLuma8(ImageBuffer::from_pixel(w, h, image::Luma([v as u8]))),
        "gray16alpha" => {
            DynamicImage::ImageLumaA16(ImageBuffer::from_pixel(w, h, image::LumaA([v, 65535])))
        }
        "rgb8" => DynamicImage::ImageRgb8(ImageBuffer::from_pixel(w, h, image::Rgb([v as u8; 3]))),
        "rgba8" => {
            DynamicImage::ImageRgba8(ImageBuffer::from_pixel(w, h, image::Rgba([v as u8; 4])))
        }
        other => panic!("no synthetic png `{other}`"),
    };
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, ImageFormat::Png).unwrap();
    out.into_inner()
}

/// One case made ready: its manifest, its name and what it runs.
struct Prepared {
    kind: String,
    case: Case,
    args: Vec<String>,
}

fn load_corpus() -> Vec<Prepared> {
    let dir = crate::root().join("tests/bad_inputs");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    let mut all = Vec::new();
    for p in paths {
        let kind = p.file_stem().unwrap().to_str().unwrap().to_string();
        let text = std::fs::read_to_string(&p).unwrap();
        let m: Manifest = toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let mut names = std::collections::BTreeSet::new();
        for case in m.case {
            assert!(
                names.insert(case.name.clone()),
                "{kind}: two cases `{}`",
                case.name
            );
            let args = case
                .args
                .clone()
                .or_else(|| m.defaults.args.clone())
                .unwrap_or_else(|| panic!("{kind}/{}: no args and no [defaults] args", case.name));
            all.push(Prepared {
                kind: kind.clone(),
                case,
                args,
            });
        }
    }
    all
}

/// What one case came to.
enum Outcome {
    Pass,
    Fail(String),
    Pending,
    /// A pending case run with `GUIDER_BAD_INPUTS_PENDING=1` that passes.
    PendingPasses,
    /// A pending case run with `GUIDER_BAD_INPUTS_PENDING=1` that still fails.
    PendingFails(String),
}

fn run_case(p: &Prepared, run_pending: bool) -> Outcome {
    if p.case.pending.is_some() && !run_pending {
        return Outcome::Pending;
    }
    let d = crate::tmp();
    let dir = d.path();
    for sub in &p.case.dirs {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    let write = |name: &str, bytes: Vec<u8>| {
        let path = dir.join(name);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, bytes).unwrap();
    };
    for (name, text) in &p.case.files {
        write(name, fill(text, dir).into_bytes());
    }
    for (name, d) in &p.case.derive {
        write(name, derived(d, dir));
    }
    let args: Vec<String> = p.args.iter().map(|a| fill(a, dir)).collect();
    let result = run_guider(&args, dir);
    if std::env::var_os("GUIDER_BAD_INPUTS_SHOW").is_some() {
        println!(
            "SHOW {}/{}: exit {:?}{} stderr: {}",
            p.kind,
            p.case.name,
            result.0,
            if result.3 { " (killed)" } else { "" },
            brief(&result.2)
        );
    }
    let message: Vec<String> = p.case.message.list().iter().map(|m| fill(m, dir)).collect();
    let verdict = judge(&result, p.case.exit, &message, p.case.clap);
    match (&p.case.pending, verdict) {
        (None, None) => Outcome::Pass,
        (None, Some(why)) => Outcome::Fail(format!("guider {}: {why}", args.join(" "))),
        (Some(_), None) => Outcome::PendingPasses,
        (Some(_), Some(why)) => Outcome::PendingFails(why),
    }
}

#[test]
fn bad_inputs() {
    let corpus = load_corpus();
    let filter = std::env::var("GUIDER_BAD_INPUTS").unwrap_or_default();
    if filter.is_empty() {
        assert!(
            corpus.len() >= MIN_CASES,
            "{} cases, fewer than {MIN_CASES}",
            corpus.len()
        );
        for c in COMMANDS {
            assert!(
                corpus
                    .iter()
                    .any(|p| p.args.first().is_some_and(|a| a == c)),
                "no case runs `guider {c}`"
            );
        }
    }
    let run_pending = std::env::var_os("GUIDER_BAD_INPUTS_PENDING").is_some();
    let chosen: Vec<&Prepared> = corpus
        .iter()
        .filter(|p| {
            let id = format!("{}/{}", p.kind, p.case.name);
            filter.split(',').any(|f| id.contains(f))
        })
        .collect();
    fixtures();
    let start = Instant::now();
    let next = AtomicUsize::new(0);
    let outcomes: Mutex<Vec<Option<Outcome>>> =
        Mutex::new((0..chosen.len()).map(|_| None).collect());
    let threads = std::thread::available_parallelism()
        .map_or(2, |n| n.get())
        .clamp(2, 4);
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(p) = chosen.get(i) else { break };
                let o =
                    std::panic::catch_unwind(|| run_case(p, run_pending)).unwrap_or_else(|_| {
                        Outcome::Fail("the test's own preparation panicked".into())
                    });
                outcomes.lock().unwrap()[i] = Some(o);
            });
        }
    });
    let outcomes: Vec<Outcome> = outcomes
        .into_inner()
        .unwrap()
        .into_iter()
        .map(Option::unwrap)
        .collect();

    // The report: counts per manifest, then the pending cases, then the failures.
    let mut counts: BTreeMap<&str, [usize; 3]> = BTreeMap::new();
    let (mut failures, mut pending, mut ready) = (Vec::new(), Vec::new(), Vec::new());
    for (p, o) in chosen.iter().zip(&outcomes) {
        let id = format!("{}/{}", p.kind, p.case.name);
        let c = counts.entry(&p.kind).or_default();
        c[0] += 1;
        match o {
            Outcome::Pass => c[1] += 1,
            Outcome::Fail(why) => failures.push(format!("{id}: {why}")),
            Outcome::Pending | Outcome::PendingFails(_) => {
                c[2] += 1;
                let now = match o {
                    Outcome::PendingFails(why) => format!(" [today: {why}]"),
                    _ => String::new(),
                };
                pending.push(format!("{id}: {}{now}", p.case.pending.as_deref().unwrap()));
            }
            Outcome::PendingPasses => {
                c[2] += 1;
                ready.push(id);
            }
        }
    }
    let mut report = format!(
        "bad-input corpus: {} cases in {:.1} s on {threads} threads\n{:<20} {:>5} {:>5} {:>7}\n",
        chosen.len(),
        start.elapsed().as_secs_f64(),
        "manifest",
        "cases",
        "pass",
        "pending"
    );
    for (k, [n, pass, pend]) in &counts {
        report += &format!("{k:<20} {n:>5} {pass:>5} {pend:>7}\n");
    }
    report += &format!("pending ({}):\n", pending.len() + ready.len());
    for p in &pending {
        report += &format!("  {p}\n");
    }
    if !ready.is_empty() {
        report += &format!(
            "pending cases that pass today (un-pend them): {}\n",
            ready.len()
        );
        for r in &ready {
            report += &format!("  {r}\n");
        }
    }
    println!("{report}");
    assert!(
        failures.is_empty(),
        "{} failing cases:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// The verdicts themselves: what counts as a clean error, a hang, a panic or a multi-line message.
#[test]
fn bad_inputs_judge() {
    let r = |code: Option<i32>, err: &str, killed| (code, String::new(), err.to_string(), killed);
    let m = |s: &[&str]| s.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let ok = "error: f.csv:3: column `x`: expected a finite number\n";
    assert_eq!(
        judge(&r(Some(2), ok, false), 2, &m(&["f.csv:3", "`x`"]), false),
        None
    );
    let warned = format!("warning: something\n{ok}");
    assert_eq!(
        judge(&r(Some(2), &warned, false), 2, &m(&["f.csv:3"]), false),
        None
    );
    for (result, why) in [
        (r(Some(2), ok, true), "no answer"),
        (r(None, "", false), "signal"),
        (
            r(Some(101), "thread 'main' panicked at src/x.rs:1:1", false),
            "panicked",
        ),
        (r(Some(0), "", false), "exit 0, expected 2"),
        (
            r(Some(2), "error: a\nerror: b\n", false),
            "2 `error:` lines",
        ),
        (
            r(Some(2), "error: a\n  more\n", false),
            "lines after the error",
        ),
        (r(Some(2), "note: x\nerror: a\n", false), "no warning"),
        (r(Some(2), ok, false), "lacks `f.csv:4`"),
    ] {
        let v = judge(&result, 2, &m(&["f.csv:4"]), false).unwrap_or_default();
        assert!(v.contains(why), "{result:?}: `{v}` lacks `{why}`");
    }
    let clap =
        "error: invalid value 'x' for '--seed <SEED>'\n\nFor more information, try '--help'.\n";
    assert_eq!(
        judge(&r(Some(2), clap, false), 2, &m(&["--seed"]), true),
        None
    );
    assert!(judge(&r(Some(2), clap, false), 2, &m(&["--seed"]), false).is_some());
}
