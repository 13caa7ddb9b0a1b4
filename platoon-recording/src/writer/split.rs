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
