//! Split recordings (`run --split-size MB`, `--split-duration S`, as rosbag2's
//! `--max-bag-size` / `--max-bag-duration`): the recording `NAME.mcap` is written as
//! `NAME_0.mcap`, `NAME_1.mcap`, ..., each a complete MCAP file with every schema and channel,
//! the run's metadata and scenario, and the metadata record `split` (`part`, `first_step`,
//! `max_bytes`, `max_duration_s`). A part ends at a step boundary, so no step is cut in two:
//! by duration when a step's simulation time reaches the part's start plus the duration (the
//! same run always splits at the same steps), by size when the part's file has reached the size
//! (a chunk is written whole, so a part passes the size by up to one compressed chunk).
//!
//! ```
//! use platoon_recording::{part_path, split_parts_of, Split};
//! use std::path::Path;
//! assert_eq!(part_path(Path::new("runs/paper.mcap"), 2), Path::new("runs/paper_2.mcap"));
//! assert!(Split::default().is_none());
//! // a name that is not a part, and whose part 0 does not exist, is one file
//! assert_eq!(split_parts_of(Path::new("/nonexistent/paper.mcap")), None);
//! ```

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// When a recording starts its next part (`None` for both: one file).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Split {
    /// A part ends once its file holds at least this many bytes.
    pub max_bytes: Option<u64>,
    /// A part ends once this much simulation time has passed since its first step [s].
    pub max_duration_s: Option<f64>,
}

impl Split {
    /// No splitting: the recording is one file.
    pub fn is_none(&self) -> bool {
        self.max_bytes.is_none() && self.max_duration_s.is_none()
    }
}

/// Part `k` of the recording `path`: `NAME_k.EXT` beside it.
pub fn part_path(path: &Path, k: usize) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}_{k}.{}", ext.to_string_lossy()),
        None => format!("{stem}_{k}"),
    };
    path.with_file_name(name)
}

/// The parts of a split recording named by `path`, in order, or `None` when `path` is one
/// file. `path` may be the recording's own name (`NAME.mcap`, when it does not exist and
/// `NAME_0.mcap` does) or any of its parts (`NAME_k.mcap`); the parts are `NAME_0.mcap`,
/// `NAME_1.mcap`, ... as long as they exist.
pub fn split_parts_of(path: &Path) -> Option<Vec<PathBuf>> {
    let base = if path.exists() {
        base_of_part(path)?
    } else {
        path.to_path_buf()
    };
    let first = part_path(&base, 0);
    if !first.is_file() {
        return None;
    }
    let parts: Vec<PathBuf> = (0..)
        .map(|k| part_path(&base, k))
        .take_while(|p| p.is_file())
        .collect();
    Some(parts)
}

/// `NAME.EXT` for a part `NAME_k.EXT` (k a number).
fn base_of_part(path: &Path) -> Option<PathBuf> {
    let stem = path.file_stem()?.to_string_lossy().into_owned();
    let (name, k) = stem.rsplit_once('_')?;
    if name.is_empty() || k.is_empty() || !k.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let base = match path.extension() {
        Some(ext) => format!("{name}.{}", ext.to_string_lossy()),
        None => name.to_string(),
    };
    Some(path.with_file_name(base))
}

/// The file of a recording's part, counting the bytes handed to it (its size on disk once
/// flushed), so that a size split needs no `stat` per step.
pub(crate) struct PartFile {
    file: BufWriter<File>,
    position: Arc<AtomicU64>,
}

impl PartFile {
    /// `file`, whose size is read through `position`.
    pub(crate) fn new(file: BufWriter<File>, position: Arc<AtomicU64>) -> PartFile {
        PartFile { file, position }
    }

    /// The buffered file, to flush and sync it.
    pub(crate) fn into_inner(self) -> BufWriter<File> {
        self.file
    }
}

impl Write for PartFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.file.write(buf)?;
        self.position.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl Seek for PartFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        let p = self.file.seek(pos)?;
        self.position.store(p, Ordering::Relaxed);
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_part_is_named_after_its_recording_and_back() {
        let p = Path::new("/tmp/x/run.mcap");
        for k in [0, 1, 10, 123] {
            let part = part_path(p, k);
            assert_eq!(
                base_of_part(&part).as_deref(),
                Some(p),
                "{}",
                part.display()
            );
        }
        assert_eq!(part_path(Path::new("run"), 3), Path::new("run_3"));
        // names that are not parts
        for name in [
            "run.mcap",
            "run_.mcap",
            "_3.mcap",
            "run_3a.mcap",
            "run_x.mcap",
        ] {
            assert_eq!(base_of_part(Path::new(name)), None, "{name}");
        }
        // an underscore in the name itself
        assert_eq!(
            base_of_part(Path::new("paper_sim_2.mcap")).as_deref(),
            Some(Path::new("paper_sim.mcap"))
        );
    }

    #[test]
    fn the_parts_of_a_split_recording_are_found_from_its_name_or_any_part() {
        let dir = std::env::temp_dir().join(format!("platoon-split-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let base = dir.join("run.mcap");
        for k in 0..3 {
            std::fs::write(part_path(&base, k), b"x").unwrap();
        }
        let want: Vec<PathBuf> = (0..3).map(|k| part_path(&base, k)).collect();
        assert_eq!(split_parts_of(&base).as_ref(), Some(&want));
        assert_eq!(split_parts_of(&part_path(&base, 2)).as_ref(), Some(&want));
        // a file of that name of its own is not a split recording
        std::fs::write(&base, b"x").unwrap();
        assert_eq!(split_parts_of(&base), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
