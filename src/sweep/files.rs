//! Files that appear whole: written aside and renamed into place, or
//! removed when unfinished; and text read with a size limit.

use std::path::{Path, PathBuf};

use anyhow::Context;

/// Writes `text` to `path` whole: into a file beside it, then renamed, so
/// that a reader (a merge) never sees half of it.
pub(crate) fn write_whole(path: &Path, text: &str) -> anyhow::Result<()> {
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
pub(crate) fn read_limited(path: &Path, limit: u64, name: &str) -> anyhow::Result<String> {
    use std::io::Read as _;
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let meta = file
        .metadata()
        .with_context(|| format!("cannot read {}", path.display()))?;
    if !meta.is_file() {
        anyhow::bail!(
            "{} is not a regular file (a device, a pipe or a directory): not a file a sweep writes",
            path.display()
        );
    }
    if meta.len() > limit {
        anyhow::bail!(
            "{} has {} bytes, more than {limit} ({name}): not a file a sweep writes",
            path.display(),
            meta.len()
        );
    }
    // It may still grow while it is read.
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .with_context(|| format!("cannot read {}", path.display()))?;
    if bytes.len() as u64 > limit {
        anyhow::bail!(
            "{} is larger than {limit} bytes ({name}): not a file a sweep writes",
            path.display()
        );
    }
    String::from_utf8(bytes).map_err(|_| anyhow::anyhow!("{} is not UTF-8 text", path.display()))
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
    pub(crate) fn create(path: &Path) -> anyhow::Result<WholeFile> {
        let aside = aside_path(path);
        let file = std::fs::File::create(&aside)
            .with_context(|| format!("cannot create {}", aside.display()))?;
        Ok(WholeFile {
            path: path.to_owned(),
            aside,
            out: Some(std::io::BufWriter::new(file)),
        })
    }

    pub(crate) fn line(&mut self, text: &str) -> anyhow::Result<()> {
        use std::io::Write;
        let out = self.out.as_mut().context("the file is finished")?;
        writeln!(out, "{text}").with_context(|| format!("cannot write {}", self.aside.display()))
    }

    pub(crate) fn finish(mut self) -> anyhow::Result<()> {
        let out = self.out.take().context("the file is finished")?;
        let file = out
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("cannot write {}", self.aside.display()))?;
        file.sync_all()
            .with_context(|| format!("cannot write {}", self.aside.display()))?;
        std::fs::rename(&self.aside, &self.path).with_context(|| {
            format!(
                "cannot rename {} to {}",
                self.aside.display(),
                self.path.display()
            )
        })
    }
}

impl Drop for WholeFile {
    fn drop(&mut self) {
        // Unfinished or its rename failed: the aside file is not wanted.
        let _ = std::fs::remove_file(&self.aside);
    }
}
