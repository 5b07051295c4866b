//! Files that appear whole: written aside and renamed into place, or
//! removed when unfinished; and text read with a size limit.

use std::path::{Path, PathBuf};

use super::SweepError;

/// An I/O error of `action` on `path`.
fn file_error(action: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> SweepError {
    let path = path.to_owned();
    move |source| SweepError::File {
        action,
        path,
        source,
    }
}

/// `path` is no file a sweep writes, for the reason `why`.
fn not_sweep_file(path: &Path, why: String) -> SweepError {
    SweepError::NotSweepFile {
        path: path.to_owned(),
        why,
    }
}

/// Writes `text` to `path` whole: into a file beside it, then renamed, so
/// that a reader (a merge) never sees half of it.
pub(crate) fn write_whole(path: &Path, text: &str) -> Result<(), SweepError> {
    let mut file = WholeFile::create(path)?;
    file.line(text.strip_suffix('\n').unwrap_or(text))?;
    file.finish()
}

/// The file beside `path` that it is written into before the rename.
fn aside_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(
        ".{}.{}.tmp",
        name.unwrap_or_default(),
        std::process::id()
    ))
}

/// The most bytes a sweep manifest may have: it holds the ranges, the
/// `--set`s and a header, a few kB; a larger file is not one.
pub const MAX_MANIFEST_BYTES: u64 = 1 << 20;

/// Reads `path` as text, refusing more than `limit` bytes (named `name`)
/// before holding them: a link to `/dev/zero` is refused, not read until
/// the memory is gone (issue 22).
pub(crate) fn read_limited(path: &Path, limit: u64, name: &str) -> Result<String, SweepError> {
    use std::io::Read as _;
    let file = std::fs::File::open(path).map_err(file_error("read", path))?;
    let meta = file.metadata().map_err(file_error("read", path))?;
    if !meta.is_file() {
        return Err(not_sweep_file(
            path,
            "is not a regular file (a device, a pipe or a directory): not a file a sweep writes"
                .into(),
        ));
    }
    if meta.len() > limit {
        return Err(not_sweep_file(
            path,
            format!(
                "has {} bytes, more than {limit} ({name}): not a file a sweep writes",
                meta.len()
            ),
        ));
    }
    // It may still grow while it is read.
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(file_error("read", path))?;
    if bytes.len() as u64 > limit {
        return Err(not_sweep_file(
            path,
            format!("is larger than {limit} bytes ({name}): not a file a sweep writes"),
        ));
    }
    String::from_utf8(bytes).map_err(|_| not_sweep_file(path, "is not UTF-8 text".into()))
}

/// A text file written aside and renamed into place when finished, so
/// that it appears whole; errors name the file. Dropped unfinished (an
/// error, a cancelled shard), it removes the file aside: nothing partial
/// is left behind (issue 22: a cancelled shard left an empty
/// `.summary-shard-I-of-N.csv.PID.tmp`).
pub(crate) struct WholeFile {
    path: PathBuf,
    aside: PathBuf,
    out: Option<std::io::BufWriter<std::fs::File>>,
}

impl WholeFile {
    pub(crate) fn create(path: &Path) -> Result<WholeFile, SweepError> {
        let aside = aside_path(path);
        let file = std::fs::File::create(&aside).map_err(file_error("create", &aside))?;
        Ok(WholeFile {
            path: path.to_owned(),
            aside,
            out: Some(std::io::BufWriter::new(file)),
        })
    }

    pub(crate) fn line(&mut self, text: &str) -> Result<(), SweepError> {
        use std::io::Write;
        let written = match self.out.as_mut() {
            Some(out) => writeln!(out, "{text}"),
            None => Err(std::io::Error::other("the file is finished")),
        };
        written.map_err(file_error("write", &self.aside))
    }

    pub(crate) fn finish(mut self) -> Result<(), SweepError> {
        let out = self.out.take();
        let file = match out {
            Some(out) => out.into_inner().map_err(|e| e.into_error()),
            None => Err(std::io::Error::other("the file is finished")),
        }
        .map_err(file_error("write", &self.aside))?;
        file.sync_all().map_err(file_error("write", &self.aside))?;
        std::fs::rename(&self.aside, &self.path).map_err(|source| SweepError::Rename {
            from: self.aside.clone(),
            to: self.path.clone(),
            source,
        })
    }
}

impl Drop for WholeFile {
    fn drop(&mut self) {
        // Unfinished or its rename failed: the aside file is not wanted.
        let _ = std::fs::remove_file(&self.aside);
    }
}
