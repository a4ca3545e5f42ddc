//! Output files that appear whole or not at all (issue 17, item 1): the bytes go to
//! `NAME.partial` in the file's own folder (so the rename stays on one file system and is
//! atomic) and are renamed to `NAME` once all are written and flushed. A full disk, an error or a
//! panic leaves no truncated `NAME` that looks complete, and an earlier `NAME` stays as it was
//! until the new one is whole. [`crate::BagWriter`] follows the same rule for MCAP files.
//!
//! The standard library has no such writer and the crates that do (`tempfile::persist`,
//! `atomicwrites`) use random temporary names; a fixed `NAME.partial` keeps runs deterministic
//! and tells a user what an interrupted run left. No `fsync`: the rule guards against partial
//! files, not against power loss.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Where a file being written to `path` is kept until it is complete: `path` with `.partial`
/// appended to its name (`timeline.csv.partial`).
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// Writes `contents` to `path` whole or not at all (the replacement of `std::fs::write` for
/// outputs).
///
/// # Errors
/// Any I/O error of creating, writing or renaming; the partial file is then removed.
pub fn write(path: impl AsRef<Path>, contents: impl AsRef<[u8]>) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(contents.as_ref())?;
    f.commit()
}

/// Encodes `img` as PNG and writes it whole or not at all (the replacement of
/// `ImageBuffer::save` for outputs: the image crate writes straight to the file).
///
/// # Errors
/// An encoding error (as [`io::ErrorKind::Other`]) or any error of [`write`].
pub fn save_png<P>(
    path: impl AsRef<Path>,
    img: &image::ImageBuffer<P, Vec<P::Subpixel>>,
) -> io::Result<()>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let mut bytes = io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(io::Error::other)?;
    write(path, bytes.into_inner())
}

/// A CSV writer into an [`AtomicFile`]: the file appears at `path` on [`finish_csv`].
///
/// # Errors
/// If the partial file cannot be created.
pub fn csv_writer(path: impl AsRef<Path>) -> io::Result<csv::Writer<AtomicFile>> {
    Ok(csv::Writer::from_writer(AtomicFile::create(path)?))
}

/// Flushes a [`csv_writer`] and renames its file into place.
///
/// # Errors
/// If flushing or renaming fails (the partial file is then removed).
pub fn finish_csv(w: csv::Writer<AtomicFile>) -> io::Result<()> {
    w.into_inner()
        .map_err(|e| io::Error::other(e.to_string()))?
        .commit()
}

/// A buffered output file that becomes `path` only on [`commit`](Self::commit); dropped
/// without it, it removes its partial file.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    partial: PathBuf,
    out: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Starts `path` (its bytes go to [`partial_path`]`(path)`, created or truncated).
    ///
    /// # Errors
    /// If the partial file cannot be created.
    pub fn create(path: impl AsRef<Path>) -> io::Result<Self> {
        let path = path.as_ref().to_path_buf();
        let partial = partial_path(&path);
        let out = BufWriter::with_capacity(1 << 16, File::create(&partial)?);
        Ok(Self {
            path,
            partial,
            out: Some(out),
        })
    }

    /// Flushes the bytes and renames the file into place.
    ///
    /// # Errors
    /// If flushing or renaming fails (the partial file is then removed, `path` left as it was).
    pub fn commit(mut self) -> io::Result<()> {
        let out = self.out.take().expect("present until commit");
        out.into_inner().map_err(|e| e.into_error())?;
        std::fs::rename(&self.partial, &self.path)
    }

    fn out(&mut self) -> io::Result<&mut BufWriter<File>> {
        self.out
            .as_mut()
            .ok_or_else(|| io::Error::other("the file was already committed"))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.out()?.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.out()?.flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // Uncommitted, or the commit failed before its rename: nothing may look complete.
        drop(self.out.take());
        if self.partial.exists() {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn write_replaces_the_file_whole() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("t.csv");
        std::fs::write(&p, "old").unwrap();
        write(&p, "a,b\n1,2\n").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "a,b\n1,2\n");
        assert_eq!(names(d.path()), ["t.csv"]);
    }

    #[test]
    fn an_uncommitted_file_leaves_nothing_and_the_old_file_as_it_was() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("t.csv");
        std::fs::write(&p, "old").unwrap();
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(&[b'x'; 100_000]).unwrap();
        assert!(d.path().join("t.csv.partial").is_file());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
        drop(f);
        assert_eq!(names(d.path()), ["t.csv"]);
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
    }

    #[test]
    fn a_file_that_cannot_be_started_is_an_error() {
        let d = tempfile::tempdir().unwrap();
        let e = write(d.path().join("no/such/dir/t.csv"), "x").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotFound);
    }
}
