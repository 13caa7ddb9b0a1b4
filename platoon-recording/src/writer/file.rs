//! A recording's file (or a part of a split one): created with every schema and channel, opened
//! with the run's identity, finished with its summary and renamed into place.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::atomic::AtomicU64;
use std::sync::Arc;

use mcap::records::Metadata;
use mcap::{Attachment, Compression, McapError, WriteOptions, Writer};
use platoon_model::Scenario;

use super::layout::{Layout, Profile};
use super::sink::mcap_error;
use super::split::PartFile;
use super::{RecordError, CHUNK_SIZE, COMPRESSION_THREADS, UNCOMPRESSED_CHUNK_SIZE, ZSTD_LEVEL};

/// The records every part of a recording starts with.
pub(super) struct PartIdentity {
    /// The metadata record `scenario`.
    pub(super) scenario: Metadata,
    /// The attachment `scenario.toml`.
    pub(super) scenario_text: String,
    /// The metadata record `recording` of a selection that thins something.
    pub(super) selection: Option<Metadata>,
}

/// The run's identity: the metadata record `scenario`.
pub(super) fn scenario_metadata(scenario: &Scenario, mode: &str, profile: Profile) -> Metadata {
    let mut metadata = Metadata {
        name: "scenario".into(),
        metadata: BTreeMap::from([
            ("name".to_string(), scenario.name.clone()),
            ("seed".to_string(), scenario.seed.to_string()),
            (
                "followers".to_string(),
                scenario.platoon.followers.to_string(),
            ),
            (
                "look_ahead".to_string(),
                scenario.platoon.look_ahead.to_string(),
            ),
            ("mode".to_string(), mode.to_string()),
            ("resolved_toml".to_string(), scenario.to_toml()),
        ]),
    };
    // the default profile's records stay as they were
    if profile != Profile::Default {
        let name = profile.name().to_string();
        metadata.metadata.insert("profile".to_string(), name);
    }
    metadata
}

/// Writes the run's identity at the start of a file (or part): the metadata record
/// `scenario`, the attachment `scenario.toml` and the selection's record `recording`.
pub(super) fn write_identity(
    writer: &mut Writer<PartFile>,
    id: &PartIdentity,
) -> Result<(), McapError> {
    // Writing the metadata closes the chunk that holds the schemas and channels.
    writer.write_metadata(&id.scenario)?;
    writer.attach(&Attachment {
        // Fixed times keep the file reproducible: same run, same bytes.
        log_time: 0,
        create_time: 0,
        name: "scenario.toml".into(),
        media_type: "application/toml".into(),
        data: Cow::Borrowed(id.scenario_text.as_bytes()),
    })?;
    if let Some(selection) = &id.selection {
        writer.write_metadata(selection)?;
    }
    Ok(())
}

/// How the chunks of a recording are compressed (`platoon run --compression`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChunkCompression {
    /// zstd at level 1 on a worker thread: about half the bytes.
    Zstd,
    /// Written as they are, without CRCs (0: "not computed", which every MCAP reader accepts),
    /// as rosbag2's `fastwrite` preset writes them: the least CPU, about twice the bytes.
    /// Measured on the paper run, the CRCs alone were a tenth of the recorded run's wall time.
    None,
}

impl ChunkCompression {
    /// The names `--compression` takes.
    pub const NAMES: [&'static str; 2] = ["zstd", "none"];

    pub fn name(self) -> &'static str {
        match self {
            ChunkCompression::Zstd => "zstd",
            ChunkCompression::None => "none",
        }
    }

    pub fn from_name(name: &str) -> Option<ChunkCompression> {
        match name {
            "zstd" => Some(ChunkCompression::Zstd),
            "none" => Some(ChunkCompression::None),
            _ => None,
        }
    }

    /// What a recording in `profile` uses unless told: zstd in the default profile; none in the
    /// `ros2` profile, which is the one to record with when recording speed matters
    /// (docs/recording.md, "Performance").
    pub fn default_for(profile: Profile) -> ChunkCompression {
        match profile {
            Profile::Default => ChunkCompression::Zstd,
            Profile::Ros2 => ChunkCompression::None,
        }
    }
}

/// Creates `partial` (a new file) and an MCAP writer on it with every schema and channel of a
/// platoon of `n` followers registered in `profile`, its chunks compressed with `compression`;
/// returns the writer, its channels and the counter of the file's bytes.
pub(super) fn create_file(
    partial: &Path,
    n: usize,
    profile: Profile,
    compression: ChunkCompression,
) -> Result<(Writer<PartFile>, Layout, Arc<AtomicU64>), RecordError> {
    let file = File::options()
        .write(true)
        .create_new(true)
        .open(partial)
        .map_err(|source| RecordError::Create {
            path: partial.to_path_buf(),
            source,
        })?;
    let mk_err = |source| mcap_error(partial, source);
    let position = Arc::new(AtomicU64::new(0));
    let (compression, crcs, chunk_size) = match compression {
        ChunkCompression::Zstd => (Some(Compression::Zstd), true, CHUNK_SIZE),
        ChunkCompression::None => (None, false, UNCOMPRESSED_CHUNK_SIZE),
    };
    let mut writer = WriteOptions::new()
        .profile(profile.header())
        .compression(compression)
        .calculate_chunk_crcs(crcs)
        .calculate_data_section_crc(crcs)
        .chunk_size(Some(chunk_size))
        .compression_level(ZSTD_LEVEL)
        .compression_threads(COMPRESSION_THREADS)
        // Assemble each chunk in memory and write it whole, instead of streaming it behind a
        // placeholder header: an open chunk never sits half-written in the file (module docs).
        .disable_seeking(true)
        .create(PartFile::new(
            BufWriter::with_capacity(256 * 1024, file),
            position.clone(),
        ))
        .map_err(mk_err)?;
    let layout = Layout::register(Some(&mut writer), n, profile).map_err(mk_err)?;
    Ok((writer, layout, position))
}

/// Finishes the file of `writer` (summary, index, sync) at `partial` and renames it to `path`;
/// returns its size.
pub(super) fn finish_file(
    mut writer: Writer<PartFile>,
    partial: &Path,
    path: &Path,
) -> Result<u64, RecordError> {
    writer.finish().map_err(|e| mcap_error(partial, e))?;
    let io_err = |source| RecordError::Io {
        path: partial.to_path_buf(),
        source,
    };
    let file = writer
        .into_inner()
        .into_inner()
        .into_inner()
        .map_err(|e| io_err(e.into_error()))?;
    file.sync_all().map_err(io_err)?;
    let bytes = file.metadata().map_err(io_err)?.len();
    drop(file);
    std::fs::rename(partial, path).map_err(|source| RecordError::Rename {
        from: partial.to_path_buf(),
        to: path.to_path_buf(),
        source,
    })?;
    Ok(bytes)
}
