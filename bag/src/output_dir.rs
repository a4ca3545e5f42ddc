//! Output folders that hold one run's files, and say so (issue 17, item 1).
//!
//! A command that writes a folder starts by [`OutputDir::prepare`]: it refuses a folder that
//! holds one of the command's inputs, moves what the folder's previous guider run wrote aside
//! (into `.guider-previous/`), and refuses (unless `force`) a folder holding files no guider run
//! listed. It then writes `guider-run.json` saying `"complete": false`, and
//! [`OutputDir::finish`] rewrites it, once the command has succeeded, with `"complete": true`
//! and the list of files written, and deletes the previous run's files. A command that fails
//! before writing anything ([`OutputDir::abandon`]: a bad config, a bad argument) leaves the
//! folder as it found it, or no folder when there was none; one that fails after writing leaves
//! its files marked incomplete. So a folder never mixes two runs' files, an interrupted or
//! failed run is marked as such, and readers of
//! guider's own outputs ([`require_complete`]: `evaluate`, `ablate`, `train-forecaster`,
//! `perception-bench --from`, `study`'s cache) refuse an incomplete one with one line.
//!
//! The manifest holds no time and no host name: the same inputs give the same bytes.

use std::collections::BTreeMap;
use std::io;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The manifest's file name inside an output folder.
pub const MANIFEST: &str = "guider-run.json";

/// Where the previous run's files wait, inside the folder, until the new run finishes.
pub const PREVIOUS: &str = ".guider-previous";

/// What `guider-run.json` says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunManifest {
    /// The guider version that wrote the folder.
    pub guider: String,
    /// The command (`nav`, `simulate`, ...).
    pub command: String,
    /// What made the outputs: the command's inputs and settings, as text.
    pub key: BTreeMap<String, String>,
    /// Whether the command finished; `false` while it runs and after it failed.
    pub complete: bool,
    /// The files it wrote, relative to the folder, `/`-separated, sorted.
    pub files: Vec<String>,
}

/// Why an output folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutputDirError {
    /// The folder holds files that no guider run listed.
    #[error("{}: holds files no guider run wrote (e.g. {example}); choose an empty or new folder, or pass --force to clear it", dir.display())]
    Foreign {
        /// The folder.
        dir: PathBuf,
        /// One such file, relative to the folder.
        example: String,
    },
    /// The output is, or holds, one of the command's inputs.
    #[error("{}: the output {} the input {}; choose another output", out.display(), if out == input { "is" } else { "folder holds" }, input.display())]
    HoldsInput {
        /// The output path.
        out: PathBuf,
        /// The input.
        input: PathBuf,
    },
    /// An output file that would overwrite a file of an input folder.
    #[error("{}: the output would overwrite a file of the input folder {}; choose another output", out.display(), input.display())]
    OverwritesInput {
        /// The output path.
        out: PathBuf,
        /// The input folder.
        input: PathBuf,
    },
    /// The path exists and is not a folder.
    #[error("{}: expected an output folder, found a file", .0.display())]
    NotAFolder(PathBuf),
    /// A guider output folder whose run did not finish.
    #[error("{}: incomplete output of `guider {command}` (its run was interrupted or failed; {MANIFEST} says \"complete\": false); run it again", dir.display())]
    Incomplete {
        /// The folder.
        dir: PathBuf,
        /// The command that was writing it.
        command: String,
    },
    /// A manifest that cannot be read.
    #[error("{}: not a guider run manifest ({msg}); remove it or pass --force", path.display())]
    BadManifest {
        /// The manifest file.
        path: PathBuf,
        /// What was wrong.
        msg: String,
    },
    /// An I/O error on the folder.
    #[error("{}: cannot write output: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The error.
        source: io::Error,
    },
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> OutputDirError + '_ {
    move |source| OutputDirError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Reads `dir/guider-run.json`; `None` when there is none.
///
/// # Errors
/// [`OutputDirError::BadManifest`] when it is there but not a manifest.
pub fn read_manifest(dir: &Path) -> Result<Option<RunManifest>, OutputDirError> {
    if !dir.is_dir() {
        return Ok(None); // not a folder: its reader says so
    }
    let path = dir.join(MANIFEST);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) => {
            return Err(OutputDirError::BadManifest {
                path,
                msg: e.to_string(),
            })
        }
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| OutputDirError::BadManifest {
            path,
            msg: e.to_string(),
        })
}

/// For a reader of a folder guider may have written: refuses it when its manifest says the run
/// did not finish. A folder without a manifest (a user's own recordings) is accepted.
///
/// # Errors
/// [`OutputDirError::Incomplete`] or [`OutputDirError::BadManifest`].
pub fn require_complete(dir: &Path) -> Result<Option<RunManifest>, OutputDirError> {
    match read_manifest(dir)? {
        Some(m) if !m.complete => Err(OutputDirError::Incomplete {
            dir: dir.to_path_buf(),
            command: m.command,
        }),
        m => Ok(m),
    }
}

/// The path made absolute without requiring it to exist: the longest existing ancestor is
/// canonicalised and the rest appended.
fn absolute(p: &Path) -> PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    let base = std::env::current_dir().unwrap_or_default().join(p);
    let mut rest = Vec::new();
    let mut cur = base.as_path();
    while let Some(parent) = cur.parent() {
        rest.push(cur.file_name().unwrap_or_default().to_os_string());
        if let Ok(c) = parent.canonicalize() {
            let mut out = c;
            for r in rest.iter().rev() {
                out.push(r);
            }
            return out;
        }
        cur = parent;
    }
    base
}

/// Refuses an output path (a file or a folder) that is one of `inputs` or, for a folder, holds
/// one. Inputs that do not exist are skipped (their own reader reports them).
///
/// # Errors
/// [`OutputDirError::HoldsInput`].
pub fn refuse_input_overlap(out: &Path, inputs: &[&Path]) -> Result<(), OutputDirError> {
    let o = absolute(out);
    for i in inputs {
        if !i.exists() {
            continue;
        }
        let a = absolute(i);
        if a == o || a.starts_with(&o) {
            return Err(OutputDirError::HoldsInput {
                out: out.to_path_buf(),
                input: i.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// For a command writing one file: [`refuse_input_overlap`], and refuses an existing `out`
/// inside an input folder (`guider scan --views V --out V/view_0_depth.png`): the reader may
/// have read it.
///
/// # Errors
/// [`OutputDirError::HoldsInput`] or [`OutputDirError::OverwritesInput`].
pub fn refuse_file_overwriting_input(out: &Path, inputs: &[&Path]) -> Result<(), OutputDirError> {
    refuse_input_overlap(out, inputs)?;
    if !out.exists() {
        return Ok(());
    }
    let o = absolute(out);
    for i in inputs.iter().filter(|i| i.is_dir()) {
        if o.starts_with(absolute(i)) {
            return Err(OutputDirError::OverwritesInput {
                out: out.to_path_buf(),
                input: i.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// Every file under `dir` (not folders), relative, `/`-separated, sorted; without the manifest.
fn files_under(dir: &Path) -> Result<Vec<String>, OutputDirError> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<String>) -> Result<(), OutputDirError> {
        for e in std::fs::read_dir(d).map_err(io_err(d))? {
            let e = e.map_err(io_err(d))?;
            let p = e.path();
            let ty = e.file_type().map_err(io_err(&p))?;
            if ty.is_dir() {
                walk(root, &p, out)?;
            } else {
                let rel = p.strip_prefix(root).unwrap_or(&p);
                let s: Vec<String> = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                out.push(s.join("/"));
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out)?;
    out.retain(|f| f != MANIFEST && !f.starts_with(&format!("{PREVIOUS}/")));
    out.sort();
    Ok(out)
}

/// The files under `dir` that a finished guider run listed: in `own` (the folder's manifest), in
/// the manifest of a sub-folder (with that manifest itself), or in that of an enclosing folder.
fn listed_files(dir: &Path, own: Option<&RunManifest>) -> std::collections::BTreeSet<String> {
    let mut listed: std::collections::BTreeSet<String> = own
        .filter(|m| m.complete)
        .map(|m| m.files.iter().cloned().collect())
        .unwrap_or_default();
    if let Ok(all) = files_under(dir) {
        for f in all.iter().filter(|f| f.ends_with(&format!("/{MANIFEST}"))) {
            let sub = &f[..f.len() - MANIFEST.len() - 1];
            if let Ok(Some(m)) = read_manifest(&dir.join(sub)) {
                if m.complete {
                    listed.insert(f.clone());
                    listed.extend(m.files.iter().map(|x| format!("{sub}/{x}")));
                }
            }
        }
    }
    let abs = absolute(dir);
    let mut prefix: Vec<String> = Vec::new();
    let mut cur = abs.as_path();
    while let (Some(parent), Some(name)) = (cur.parent(), cur.file_name()) {
        prefix.insert(0, name.to_string_lossy().into_owned());
        if let Ok(Some(m)) = read_manifest(parent) {
            if m.complete {
                let p = format!("{}/", prefix.join("/"));
                listed.extend(
                    m.files
                        .iter()
                        .filter_map(|x| x.strip_prefix(&p).map(str::to_string)),
                );
            }
        }
        cur = parent;
    }
    listed
}

/// Removes the folders under `dir` (not `dir`) left empty.
fn remove_empty_folders(dir: &Path) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if e.file_type().is_ok_and(|t| t.is_dir()) {
            remove_empty_folders(&p);
            let _ = std::fs::remove_dir(&p); // fails, harmlessly, when not empty
        }
    }
}

fn write_manifest(dir: &Path, m: &RunManifest) -> Result<(), OutputDirError> {
    let path = dir.join(MANIFEST);
    let mut text = serde_json::to_string_pretty(m).expect("a manifest serialises");
    text.push('\n');
    crate::atomic::write(&path, text).map_err(io_err(&path))
}

/// An output folder being written; see the module documentation.
#[derive(Debug)]
pub struct OutputDir {
    dir: PathBuf,
    manifest: RunManifest,
    /// The folder did not exist before [`OutputDir::prepare`].
    created: bool,
    /// The previous run's manifest text, when its files are in [`PREVIOUS`].
    previous: Option<Option<String>>,
}

/// Moves (or, with `to` = `None`, removes) the files `rel` of `from`.
fn move_files(from: &Path, rel: &[String], to: Option<&Path>) -> Result<(), OutputDirError> {
    for f in rel {
        let p = from.join(f);
        match to {
            None => std::fs::remove_file(&p).map_err(io_err(&p))?,
            Some(to) => {
                let q = to.join(f);
                if let Some(parent) = q.parent() {
                    std::fs::create_dir_all(parent).map_err(io_err(parent))?;
                }
                std::fs::rename(&p, &q).map_err(io_err(&p))?;
            }
        }
    }
    remove_empty_folders(from);
    Ok(())
}

impl OutputDir {
    /// Makes `dir` ready for `command`'s outputs: refuses it when it is or holds one of
    /// `inputs`; creates it; removes what the previous guider run there wrote (everything, when
    /// that run did not finish); refuses files no run listed unless `force`, which removes them;
    /// and marks it incomplete until [`finish`](Self::finish).
    ///
    /// # Errors
    /// See [`OutputDirError`]; nothing is removed when the folder is refused.
    pub fn prepare(
        dir: &Path,
        command: &str,
        key: BTreeMap<String, String>,
        inputs: &[&Path],
        force: bool,
    ) -> Result<Self, OutputDirError> {
        refuse_input_overlap(dir, inputs)?;
        if dir.exists() && !dir.is_dir() {
            return Err(OutputDirError::NotAFolder(dir.to_path_buf()));
        }
        let created = !dir.exists();
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let present = files_under(dir)?;
        let previous = if force { None } else { read_manifest(dir)? };
        // What goes: everything when forced or when the previous run did not finish (it started
        // on a clean folder, so all of it is its own); else the files guider runs listed (this
        // folder's, a sub-folder's own run, or an enclosing folder's run, such as `demo`'s
        // `nav/`), and anything else is a stranger's.
        let unfinished = matches!(&previous, Some(m) if !m.complete);
        if !(force || unfinished) {
            let listed = listed_files(dir, previous.as_ref());
            if let Some(f) = present.iter().find(|f| !listed.contains(*f)) {
                return Err(OutputDirError::Foreign {
                    dir: dir.to_path_buf(),
                    example: f.clone(),
                });
            }
        }
        let remove = present;
        let manifest = RunManifest {
            guider: env!("CARGO_PKG_VERSION").to_string(),
            command: command.to_string(),
            key,
            complete: false,
            files: Vec::new(),
        };
        // The previous run's files wait in PREVIOUS (a rename, on the same file system) so that a
        // run refused before writing anything can put them back. A forced or unfinished
        // previous run's files are not worth keeping: they go now.
        let stash = dir.join(PREVIOUS);
        if stash.exists() {
            std::fs::remove_dir_all(&stash).map_err(io_err(&stash))?;
        }
        let keep = !(force || unfinished || remove.is_empty());
        let old_manifest = std::fs::read_to_string(dir.join(MANIFEST)).ok();
        // Marked incomplete before anything moves: an interruption from here on leaves a folder
        // that says so.
        write_manifest(dir, &manifest)?;
        move_files(dir, &remove, keep.then_some(stash.as_path()))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            manifest,
            created,
            previous: keep.then_some(old_manifest),
        })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Marks the folder complete, listing every file in it.
    ///
    /// # Errors
    /// If the folder cannot be listed or the manifest written.
    pub fn finish(mut self) -> Result<RunManifest, OutputDirError> {
        self.manifest.files = files_under(&self.dir)?;
        self.manifest.complete = true;
        write_manifest(&self.dir, &self.manifest)?;
        let stash = self.dir.join(PREVIOUS);
        if stash.exists() {
            std::fs::remove_dir_all(&stash).map_err(io_err(&stash))?;
        }
        Ok(self.manifest)
    }

    /// Ends the run with the command's result: [`finish`](Self::finish) when it succeeded
    /// (a failure to write the manifest becomes the error), [`abandon`](Self::abandon) when not.
    ///
    /// # Errors
    /// The command's error, or the manifest's.
    pub fn close<T, E: From<OutputDirError>>(self, result: Result<T, E>) -> Result<T, E> {
        match result {
            Ok(v) => {
                self.finish()?;
                Ok(v)
            }
            Err(e) => {
                self.abandon();
                Err(e)
            }
        }
    }

    /// The command failed. When it wrote nothing, the folder is put back as it was (the
    /// previous run's files and manifest restored, or the folder removed when this run made
    /// it); else its files stay, marked incomplete, and the previous run's are deleted.
    pub fn abandon(self) {
        let stash = self.dir.join(PREVIOUS);
        let wrote = files_under(&self.dir).map_or(true, |f| !f.is_empty());
        if wrote {
            let _ = std::fs::remove_dir_all(&stash);
            return;
        }
        if self.created {
            let _ = std::fs::remove_dir_all(&self.dir);
            return;
        }
        // When nothing was kept (a forced or unfinished previous run), the folder stays empty
        // and says this run did not finish.
        if let Some(old) = &self.previous {
            if let Ok(files) = files_under(&stash) {
                let _ = move_files(&stash, &files, Some(&self.dir));
            }
            let _ = std::fs::remove_dir_all(&stash);
            match old {
                Some(text) => {
                    let _ = crate::atomic::write(self.dir.join(MANIFEST), text);
                }
                None => {
                    let _ = std::fs::remove_file(self.dir.join(MANIFEST));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(v: &str) -> BTreeMap<String, String> {
        BTreeMap::from([("seed".to_string(), v.to_string())])
    }

    #[test]
    fn a_rerun_replaces_the_previous_runs_files_and_lists_its_own() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let o = OutputDir::prepare(&out, "nav", key("0"), &[], false).unwrap();
        assert!(!read_manifest(&out).unwrap().unwrap().complete);
        std::fs::create_dir_all(out.join("layers")).unwrap();
        std::fs::write(out.join("layers/motion.npy"), "m").unwrap();
        std::fs::write(out.join("timeline.csv"), "t").unwrap();
        let m = o.finish().unwrap();
        assert_eq!(m.files, ["layers/motion.npy", "timeline.csv"]);
        assert!(m.complete);
        // The second run writes only timeline.csv: motion.npy of the first must not survive.
        let o = OutputDir::prepare(&out, "nav", key("1"), &[], false).unwrap();
        assert!(!out.join("layers").exists());
        std::fs::write(out.join("timeline.csv"), "t2").unwrap();
        let m = o.finish().unwrap();
        assert_eq!(m.files, ["timeline.csv"]);
        assert_eq!(m.key, key("1"));
    }

    #[test]
    fn a_run_that_fails_before_writing_puts_the_folder_back() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        OutputDir::prepare(&out, "nav", key("0"), &[], false)
            .unwrap()
            .abandon();
        assert!(!out.exists(), "a folder made for nothing is removed");
        let o = OutputDir::prepare(&out, "nav", key("0"), &[], false).unwrap();
        std::fs::write(out.join("timeline.csv"), "first").unwrap();
        let first = o.finish().unwrap();
        // A second run with a typo fails before writing: the first run's outputs are back.
        let o = OutputDir::prepare(&out, "nav", key("1"), &[], false).unwrap();
        assert!(!out.join("timeline.csv").exists());
        o.abandon();
        assert_eq!(
            std::fs::read_to_string(out.join("timeline.csv")).unwrap(),
            "first"
        );
        assert_eq!(read_manifest(&out).unwrap().unwrap(), first);
        assert!(!out.join(PREVIOUS).exists());
        // A third fails after writing: its file stays, marked incomplete, the first run's gone.
        let o = OutputDir::prepare(&out, "nav", key("2"), &[], false).unwrap();
        std::fs::write(out.join("peaks.csv"), "half").unwrap();
        o.abandon();
        assert!(!out.join("timeline.csv").exists());
        assert!(!out.join(PREVIOUS).exists());
        assert!(require_complete(&out).is_err());
    }

    #[test]
    fn a_stage_may_rewrite_a_folder_of_an_enclosing_or_enclosed_run() {
        let d = tempfile::tempdir().unwrap();
        let o = OutputDir::prepare(d.path(), "demo", key("0"), &[], false).unwrap();
        std::fs::create_dir(d.path().join("nav")).unwrap();
        std::fs::write(d.path().join("nav/belief.npy"), "demo").unwrap();
        o.finish().unwrap();
        // `guider nav --out DIR/nav` after `guider demo --out DIR`.
        let o = OutputDir::prepare(&d.path().join("nav"), "nav", key("1"), &[], false).unwrap();
        std::fs::write(d.path().join("nav/belief.npy"), "nav").unwrap();
        o.finish().unwrap();
        // And the demo again over both.
        OutputDir::prepare(d.path(), "demo", key("0"), &[], false).unwrap();
        assert!(!d.path().join("nav").exists());
    }

    #[test]
    fn a_strangers_file_is_refused_and_kept_unless_forced() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("notes.txt"), "mine").unwrap();
        let e = OutputDir::prepare(d.path(), "nav", key("0"), &[], false).unwrap_err();
        assert!(e.to_string().contains("notes.txt"), "{e}");
        assert!(e.to_string().contains("--force"), "{e}");
        assert!(d.path().join("notes.txt").exists());
        assert!(read_manifest(d.path()).unwrap().is_none());
        // Also beside a finished run's files.
        let sub = d.path().join("run");
        OutputDir::prepare(&sub, "nav", key("0"), &[], false)
            .unwrap()
            .finish()
            .unwrap();
        std::fs::write(sub.join("extra.csv"), "x").unwrap();
        assert!(OutputDir::prepare(&sub, "nav", key("0"), &[], false).is_err());
        OutputDir::prepare(d.path(), "nav", key("0"), &[], true).unwrap();
        assert!(!d.path().join("notes.txt").exists());
    }

    #[test]
    fn an_unfinished_run_is_refused_by_readers_and_cleared_by_the_next_run() {
        let d = tempfile::tempdir().unwrap();
        let o = OutputDir::prepare(d.path(), "simulate", key("1"), &[], false).unwrap();
        std::fs::write(d.path().join("P1_T1.mcap"), "half").unwrap();
        drop(o); // interrupted: no finish
        let e = require_complete(d.path()).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "{}: incomplete output of `guider simulate` (its run was interrupted or failed; guider-run.json says \"complete\": false); run it again",
                d.path().display()
            )
        );
        OutputDir::prepare(d.path(), "simulate", key("0"), &[], false).unwrap();
        assert!(!d.path().join("P1_T1.mcap").exists());
        // A folder guider never wrote is a user's: readers accept it.
        let mine = tempfile::tempdir().unwrap();
        assert!(require_complete(mine.path()).unwrap().is_none());
    }

    #[test]
    fn an_output_that_is_or_holds_an_input_is_refused_before_anything_changes() {
        let d = tempfile::tempdir().unwrap();
        let input = d.path().join("odom.csv");
        std::fs::write(&input, "t,x\n").unwrap();
        let e = OutputDir::prepare(d.path(), "nav", key("0"), &[&input], true).unwrap_err();
        assert!(matches!(e, OutputDirError::HoldsInput { .. }), "{e}");
        assert!(input.exists());
        assert!(refuse_input_overlap(&input, &[&input]).is_err());
        // Through another spelling of the same path.
        let dotted = d.path().join(".").join("odom.csv");
        assert!(refuse_input_overlap(&dotted, &[&input]).is_err());
        assert!(refuse_input_overlap(&d.path().join("new"), &[&input]).is_ok());
        // A file where a folder is wanted.
        let e = OutputDir::prepare(&input, "nav", key("0"), &[], false).unwrap_err();
        assert!(matches!(e, OutputDirError::NotAFolder(_)), "{e}");
    }
}
