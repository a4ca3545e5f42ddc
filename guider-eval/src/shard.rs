//! Deterministic shards of a study (issue 18, item 1): `guider simulate`, `evaluate` and
//! `ablate` with `--shard K/N` do the K-th of N parts of the work, and `guider merge` puts the
//! parts together into exactly the files one process writes.
//!
//! # The rule
//!
//! A command lists its units in one fixed order that depends on its inputs and arguments only
//! (simulate: the (participant, task) pairs, participants first; evaluate: the trial files by
//! name; ablate: every (config, trial) pair, base config first, then the variants in the order
//! given, each over the trial files by name). Unit `i` (0-based) belongs to shard `i mod N + 1`.
//! Round robin, not blocks: a study's expensive units (long tasks, perceiving configs) are
//! spread over the shards instead of filling one.
//!
//! # The part
//!
//! Each shard writes its results into its own folder with [`SHARD_MANIFEST`]: the guider version,
//! the command, K and N, the command's settings, a hash of every config (its resolved plan) and
//! of every input file, the whole unit list and the shard's own units, and, under Slurm, the job
//! and array task ids. [`read_parts`] refuses parts that do not belong together, a shard missing
//! or given twice, and a part whose units are not the ones the rule gives it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::out_err;
use crate::EvalError;

/// The manifest's file name inside a part folder.
pub const SHARD_MANIFEST: &str = "shard.json";

/// The rule, as the manifest states it.
pub const RULE: &str =
    "round-robin: unit i (0-based, in the order of `units`) belongs to shard i mod N + 1";

/// The most shards one study is cut into.
pub const MAX_SHARDS: u32 = 100_000;

/// The K-th of N shards (1 ≤ K ≤ N).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 1-based.
    pub k: u32,
    /// The number of shards.
    pub n: u32,
}

impl Shard {
    /// Parses `K/N` (the value of `--shard`).
    ///
    /// # Errors
    /// A one-line message naming what was expected.
    pub fn parse(s: &str) -> Result<Self, String> {
        let bad = || format!("{s:?}: expected K/N with 1 ≤ K ≤ N ≤ {MAX_SHARDS}, e.g. 2/8");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (u32, u32) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || k > n || n > MAX_SHARDS {
            return Err(bad());
        }
        Ok(Self { k, n })
    }

    /// Whether unit `i` (0-based) is this shard's.
    pub fn owns(&self, i: usize) -> bool {
        i % self.n as usize == (self.k - 1) as usize
    }

    /// The indices of this shard's units among `count`.
    pub fn select(&self, count: usize) -> Vec<usize> {
        (0..count).filter(|&i| self.owns(i)).collect()
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// What `shard.json` says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardManifest {
    /// The guider version that wrote the part.
    pub guider: String,
    /// `simulate`, `evaluate` or `ablate`.
    pub command: String,
    /// This part's shard, 1-based.
    pub shard: u32,
    /// The number of shards.
    pub shards: u32,
    /// How units are given to shards ([`RULE`]).
    pub rule: String,
    /// The command's settings (paths as given, seeds, participants, tasks).
    pub settings: BTreeMap<String, String>,
    /// Each config's name and the FNV-1a hash of its resolved plan ([`plan_hash`]).
    pub configs: BTreeMap<String, String>,
    /// Each input file's name and the FNV-1a hash of its bytes ([`file_hash`]).
    pub inputs: BTreeMap<String, String>,
    /// Every unit of the study, in the rule's order.
    pub units: Vec<String>,
    /// This shard's units.
    pub mine: Vec<String>,
    /// Under Slurm: `SLURM_JOB_ID`, `SLURM_ARRAY_JOB_ID`, `SLURM_ARRAY_TASK_ID` as set.
    pub slurm: BTreeMap<String, String>,
}

impl ShardManifest {
    /// A manifest for shard `shard` of a study with `units`; `mine` follows the rule, `slurm`
    /// comes from the environment.
    pub fn new(
        command: &str,
        shard: Shard,
        settings: BTreeMap<String, String>,
        configs: BTreeMap<String, String>,
        inputs: BTreeMap<String, String>,
        units: Vec<String>,
    ) -> Self {
        let mine = shard
            .select(units.len())
            .into_iter()
            .map(|i| units[i].clone())
            .collect();
        let slurm = ["SLURM_JOB_ID", "SLURM_ARRAY_JOB_ID", "SLURM_ARRAY_TASK_ID"]
            .iter()
            .filter_map(|k| std::env::var(k).ok().map(|v| (k.to_string(), v)))
            .collect();
        Self {
            guider: env!("CARGO_PKG_VERSION").to_string(),
            command: command.to_string(),
            shard: shard.k,
            shards: shard.n,
            rule: RULE.to_string(),
            settings,
            configs,
            inputs,
            units,
            mine,
            slurm,
        }
    }

    /// The first field in which two parts' studies differ, as text for a message; `None` when
    /// they are parts of one study.
    fn differs_from(&self, o: &Self) -> Option<String> {
        let first = |a: &BTreeMap<String, String>, b: &BTreeMap<String, String>| {
            let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            keys.into_iter()
                .find(|k| a.get(*k) != b.get(*k))
                .map(|k| k.to_string())
        };
        if self.guider != o.guider {
            return Some(format!("guider version {} vs {}", o.guider, self.guider));
        }
        if self.command != o.command {
            return Some(format!("command {} vs {}", o.command, self.command));
        }
        if self.shards != o.shards {
            return Some(format!("{} shards vs {}", o.shards, self.shards));
        }
        if self.rule != o.rule {
            return Some("the shard rule".into());
        }
        if let Some(k) = first(&self.settings, &o.settings) {
            return Some(format!("setting `{k}`"));
        }
        if let Some(k) = first(&self.configs, &o.configs) {
            return Some(format!("config `{k}` (its plan hash)"));
        }
        if let Some(k) = first(&self.inputs, &o.inputs) {
            return Some(format!("input `{k}` (its hash)"));
        }
        if self.units != o.units {
            return Some("the unit list".into());
        }
        None
    }
}

/// `fnv1a64:` and the hash of `bytes`, as manifests write it.
pub fn hash_text(bytes: &[u8]) -> String {
    format!("fnv1a64:{:016x}", guider_core::hash::fnv1a64(bytes))
}

/// The hash of a file's bytes.
///
/// # Errors
/// The file cannot be read.
pub fn file_hash(path: &Path) -> Result<String, EvalError> {
    let b = std::fs::read(path)
        .map_err(|e| EvalError::Usage(format!("{}: cannot read input: {e}", path.display())))?;
    Ok(hash_text(&b))
}

/// The hash of a resolved plan: its [`guider_core::Plan::describe`] text, which lists every
/// stage with its plugin, parameters, trigger and wiring, and the program sections.
pub fn plan_hash(plan: &guider_core::Plan) -> String {
    hash_text(plan.describe().as_bytes())
}

/// Writes `m` into the part folder `dir`.
///
/// # Errors
/// The file cannot be written.
pub fn write_manifest(dir: &Path, m: &ShardManifest) -> Result<(), EvalError> {
    let p = dir.join(SHARD_MANIFEST);
    let mut text = serde_json::to_string_pretty(m).expect("a shard manifest serialises");
    text.push('\n');
    guider_bag::atomic::write(&p, text).map_err(out_err(&p))
}

/// Reads the parts of one study and checks that they belong together: every part a finished
/// guider run with a [`SHARD_MANIFEST`], every manifest describing the same study (command,
/// version, shard count, settings, configs, inputs, units), every shard 1..=N exactly once, and
/// each part's units the ones the rule gives its shard. Returns the parts in shard order.
///
/// # Errors
/// One line naming the part and the problem.
pub fn read_parts(parts: &[PathBuf]) -> Result<Vec<(PathBuf, ShardManifest)>, EvalError> {
    if parts.is_empty() {
        return Err(EvalError::Usage(
            "no part folder given: expected `guider merge PART_DIR... --out DIR`".into(),
        ));
    }
    let mut read = Vec::new();
    for p in parts {
        if guider_bag::output_dir::require_complete(p)?.is_none() {
            return Err(EvalError::Usage(format!(
                "{}: not a part written by guider (no guider-run.json); expected the --out folder of a run with --shard",
                p.display()
            )));
        }
        let f = p.join(SHARD_MANIFEST);
        let text = std::fs::read_to_string(&f).map_err(|e| {
            EvalError::Usage(format!(
                "{}: cannot read the shard manifest: {e}; expected the --out folder of a run with --shard",
                f.display()
            ))
        })?;
        let m: ShardManifest = serde_json::from_str(&text)
            .map_err(|e| EvalError::Usage(format!("{}: bad shard manifest: {e}", f.display())))?;
        read.push((p.clone(), m));
    }
    let (first, m0) = &read[0];
    for (p, m) in &read[1..] {
        if let Some(what) = m0.differs_from(m) {
            return Err(EvalError::Usage(format!(
                "{}: shard {}/{} is not a part of the study of {} ({what} differs)",
                p.display(),
                m.shard,
                m.shards,
                first.display()
            )));
        }
    }
    let n = m0.shards;
    let mut by_k: BTreeMap<u32, &Path> = BTreeMap::new();
    for (p, m) in &read {
        if m.shard == 0 || m.shard > n {
            return Err(EvalError::Usage(format!(
                "{}: shard {}/{n} is out of range",
                p.display(),
                m.shard
            )));
        }
        if let Some(q) = by_k.insert(m.shard, p) {
            return Err(EvalError::Usage(format!(
                "shard {}/{n} given twice: {} and {}",
                m.shard,
                q.display(),
                p.display()
            )));
        }
        let want: Vec<&String> = Shard { k: m.shard, n }
            .select(m.units.len())
            .into_iter()
            .map(|i| &m.units[i])
            .collect();
        if m.mine.iter().collect::<Vec<_>>() != want {
            return Err(EvalError::Usage(format!(
                "{}: shard {}/{n} lists units the rule does not give it",
                p.display(),
                m.shard
            )));
        }
    }
    if let Some(k) = (1..=n).find(|k| !by_k.contains_key(k)) {
        let missing: Vec<String> = (1..=n)
            .filter(|k| !by_k.contains_key(k))
            .map(|k| k.to_string())
            .collect();
        return Err(EvalError::Usage(format!(
            "shard {k}/{n} is missing (missing: {}; {} part(s) given); a merge needs every shard exactly once",
            missing.join(", "),
            read.len()
        )));
    }
    read.sort_by_key(|(_, m)| m.shard);
    Ok(read)
}

/// Puts `from` at `to`: a hard link when the file system allows it (parts and the merge on
/// one disk), else a copy written as `to.partial` and renamed into place.
///
/// # Errors
/// Neither works.
pub fn link_or_copy(from: &Path, to: &Path) -> Result<(), EvalError> {
    if let Some(d) = to.parent() {
        std::fs::create_dir_all(d).map_err(out_err(d))?;
    }
    let _ = std::fs::remove_file(to);
    if std::fs::hard_link(from, to).is_ok() {
        return Ok(());
    }
    // A copy goes through a partial file renamed into place, like every output (a full disk
    // leaves no truncated file that looks complete).
    let mut src = std::fs::File::open(from)
        .map_err(|e| EvalError::Usage(format!("{}: cannot read part file: {e}", from.display())))?;
    let mut dst = guider_bag::atomic::AtomicFile::create(to).map_err(out_err(to))?;
    std::io::copy(&mut src, &mut dst).map_err(out_err(to))?;
    dst.commit().map_err(out_err(to))
}

/// Every file under `dir` (relative, sorted), for copying a part's per-trial folders.
///
/// # Errors
/// The folder cannot be listed.
pub fn files_under(dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
        for e in std::fs::read_dir(d)? {
            let p = e?.path();
            if p.is_dir() {
                walk(root, &p, out)?;
            } else if let Ok(r) = p.strip_prefix(root) {
                out.push(r.to_path_buf());
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    if dir.is_dir() {
        walk(dir, dir, &mut out)
            .map_err(|e| EvalError::Usage(format!("{}: cannot list: {e}", dir.display())))?;
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_parses_k_of_n_and_refuses_the_rest() {
        assert_eq!(Shard::parse("2/8"), Ok(Shard { k: 2, n: 8 }));
        assert_eq!(Shard::parse("1/1"), Ok(Shard { k: 1, n: 1 }));
        for bad in ["0/4", "5/4", "4", "a/4", "1/0", "-1/4", "1/100001", ""] {
            let e = Shard::parse(bad).unwrap_err();
            assert!(e.contains("expected K/N"), "{bad}: {e}");
        }
    }

    #[test]
    fn every_unit_belongs_to_exactly_one_shard_round_robin() {
        for n in 1..=7u32 {
            for count in 0..20usize {
                let mut seen = vec![0; count];
                for k in 1..=n {
                    for i in (Shard { k, n }).select(count) {
                        seen[i] += 1;
                        assert_eq!(i % n as usize, (k - 1) as usize);
                    }
                }
                assert!(seen.iter().all(|&c| c == 1), "n {n} count {count}");
            }
        }
        // 10 units over 4 shards: 1 5 9 | 2 6 10 | 3 7 | 4 8 (1-based).
        assert_eq!(Shard { k: 1, n: 4 }.select(10), vec![0, 4, 8]);
        assert_eq!(Shard { k: 4, n: 4 }.select(10), vec![3, 7]);
    }

    fn part(dir: &Path, k: u32, n: u32, units: &[&str], config: &str) -> PathBuf {
        let p = dir.join(format!("part{k}"));
        std::fs::create_dir_all(&p).unwrap();
        let run =
            guider_bag::output_dir::OutputDir::prepare(&p, "evaluate", BTreeMap::new(), &[], true)
                .unwrap();
        let m = ShardManifest::new(
            "evaluate",
            Shard { k, n },
            [("trials".to_string(), "t".to_string())].into(),
            [("guider".to_string(), config.to_string())].into(),
            BTreeMap::new(),
            units.iter().map(|u| u.to_string()).collect(),
        );
        write_manifest(&p, &m).unwrap();
        run.finish().unwrap();
        p
    }

    #[test]
    fn parts_that_do_not_make_one_study_are_refused_with_the_reason() {
        let d = std::env::temp_dir().join(format!("guider-eval-shard-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let units = ["a", "b", "c", "d", "e"];
        let p1 = part(&d, 1, 3, &units, "x");
        let p2 = part(&d, 2, 3, &units, "x");
        let p3 = part(&d, 3, 3, &units, "x");
        let ok = read_parts(&[p3.clone(), p1.clone(), p2.clone()]).unwrap();
        assert_eq!(
            ok.iter().map(|(_, m)| m.mine.join("")).collect::<Vec<_>>(),
            ["ad", "be", "c"]
        );
        let e = read_parts(&[p1.clone(), p2.clone()])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "shard 3/3 is missing (missing: 3; 2 part(s) given); a merge needs every shard exactly once"
        );
        let e = read_parts(&[p1.clone(), p2.clone(), p2.clone(), p3.clone()])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            format!(
                "shard 2/3 given twice: {} and {}",
                p2.display(),
                p2.display()
            )
        );
        let other = d.join("other");
        std::fs::create_dir_all(&other).unwrap();
        let q3 = part(&other, 3, 3, &units, "y");
        let e = read_parts(&[p1.clone(), p2.clone(), q3.clone()])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            format!(
                "{}: shard 3/3 is not a part of the study of {} (config `guider` (its plan hash) differs)",
                q3.display(),
                p1.display()
            )
        );
        // A part still being written (or failed) is refused by its guider-run.json.
        let m = std::fs::read_to_string(p3.join("guider-run.json")).unwrap();
        std::fs::write(
            p3.join("guider-run.json"),
            m.replace("\"complete\": true", "\"complete\": false"),
        )
        .unwrap();
        let e = read_parts(&[p1, p2, p3]).unwrap_err().to_string();
        assert!(e.contains("incomplete output of `guider evaluate`"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
