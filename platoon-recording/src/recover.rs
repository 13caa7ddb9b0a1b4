//! Recovering a truncated or corrupt recording: what is intact, written again as a finished,
//! indexed MCAP.
//!
//! The input is read with [`scan`] as far as it is intact. The copy has the same schemas and
//! channels (same ids), every message up to the last whole step (a step the break cut in two
//! is left out, [`crate::replay`]), the metadata and the attachments, in chunks with a summary
//! and message indexes, so seeking readers open it. It is written under a temporary name
//! beside the output and renamed when complete; the input is only read.

use std::borrow::Cow;
use std::fs::File;
use std::io::BufWriter;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use crate::reader::header_profile;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, McapError, WriteOptions};

use crate::reader::{scan, Break, FileInfo, Item, Skip};
use crate::replay::{replay, DroppedStep, ReplayError};
use crate::writer::temp_path;

/// Why a recovery failed.
#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    #[error("{}: nothing can be recovered: {why}", .input.display())]
    Nothing { input: PathBuf, why: String },
    #[error("{}: {source}", .input.display())]
    Replay { input: PathBuf, source: ReplayError },
    #[error("cannot write {}: {source}", .path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write {}: {source}", .path.display())]
    Mcap { path: PathBuf, source: McapError },
}

/// What a recovery kept.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Recovery {
    pub output: PathBuf,
    pub output_bytes: u64,
    /// Messages of the input that were readable, and of those the messages written.
    pub messages_read: u64,
    pub messages_kept: u64,
    /// Whole steps written (`/plant/truth` messages), first and last.
    pub steps_kept: u64,
    pub first_step: Option<u64>,
    pub last_step: Option<u64>,
    /// The step the break cut in two, left out.
    pub dropped: Option<DroppedStep>,
    /// Steps that damaged places cut, left out.
    pub cut: Vec<DroppedStep>,
    /// The damaged places that reading went past.
    pub skipped: Vec<Skip>,
    /// Where the input breaks (`None`: it was a finished file).
    pub broke: Option<Break>,
    pub input_bytes: u64,
    pub intact_bytes: u64,
}

/// Writes the intact part of the recording `bytes` (read from `input`) to `output` (module
/// docs). The caller has checked that `output` may be written and is not `input`.
pub fn recover(bytes: &[u8], input: &Path, output: &Path) -> Result<Recovery, RecoverError> {
    let info = FileInfo::of(bytes);
    if info.channels.is_empty() {
        let why = match &info.scan.broke {
            Some(b) => format!("it breaks before its first channel, {b}"),
            None => "it has no channel".to_string(),
        };
        return Err(RecoverError::Nothing {
            input: input.to_path_buf(),
            why,
        });
    }
    // A platoon recording keeps whole steps only; any other MCAP keeps every intact message.
    let played = match replay(bytes, &info, &mut []) {
        Ok(p) => Some(p),
        Err(ReplayError::NotPlatoon(_)) => None,
        Err(source) => {
            return Err(RecoverError::Replay {
                input: input.to_path_buf(),
                source,
            })
        }
    };
    let keep = played
        .as_ref()
        .map_or(info.messages, |p| p.complete_messages);
    // steps that a damaged place cut are left out too
    let cut: Vec<(u64, u64)> = played.as_ref().map_or_else(Vec::new, |p| {
        p.cut
            .iter()
            .map(|d| (d.first_message, d.first_message + d.messages))
            .collect()
    });

    let tmp = temp_path(output, "partial");
    let result = write_copy(bytes, &tmp, keep, &cut);
    let (bytes_written, written) = match result {
        Ok(b) => b,
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
    };
    std::fs::rename(&tmp, output).map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        RecoverError::Io {
            path: output.to_path_buf(),
            source,
        }
    })?;
    Ok(Recovery {
        output: output.to_path_buf(),
        output_bytes: bytes_written,
        messages_read: info.messages,
        messages_kept: written,
        steps_kept: played.as_ref().map_or(0, |p| p.steps),
        first_step: played.as_ref().and_then(|p| p.first_step),
        last_step: played.as_ref().and_then(|p| p.last_step),
        cut: played.as_ref().map_or_else(Vec::new, |p| p.cut.clone()),
        dropped: played.and_then(|p| p.dropped),
        skipped: info.scan.skipped.clone(),
        broke: info.scan.broke.clone(),
        input_bytes: info.scan.file_bytes,
        intact_bytes: info.scan.intact_bytes,
    })
}

/// Writes the copy to `path` (a new file): the first `keep` messages but those in the index
/// ranges `cut` and those whose channel was lost, and everything else that was read. Returns
/// its size and the messages written.
fn write_copy(
    bytes: &[u8],
    path: &Path,
    keep: u64,
    cut: &[(u64, u64)],
) -> Result<(u64, u64), RecoverError> {
    let io_err = |source| RecoverError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mcap_err = |source| match source {
        McapError::Io(source) => RecoverError::Io {
            path: path.to_path_buf(),
            source,
        },
        source => RecoverError::Mcap {
            path: path.to_path_buf(),
            source,
        },
    };
    let file = File::options()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(io_err)?;
    let mut w = WriteOptions::new()
        .profile(header_profile(bytes).unwrap_or_default())
        .compression(Some(Compression::Zstd))
        .chunk_size(Some(1024 * 1024))
        .compression_threads(0)
        .create(BufWriter::with_capacity(256 * 1024, file))
        .map_err(mcap_err)?;
    let mut failure = None;
    let mut index = 0u64;
    let mut written = 0u64;
    let mut channels = std::collections::BTreeSet::new();
    scan(bytes, |item| {
        let r = match item {
            Item::Schema {
                id,
                name,
                encoding,
                data,
            } => w.add_schema_with_id(id, name, encoding, data).map(drop),
            Item::Channel {
                id,
                schema_id,
                topic,
                message_encoding,
                metadata,
            } => {
                let r = w.add_channel_with_id(id, schema_id, topic, message_encoding, metadata);
                if r.is_ok() {
                    channels.insert(id);
                }
                r.map(drop)
            }
            Item::Message {
                channel,
                sequence,
                log_time,
                publish_time,
                data,
            } => {
                let i = index;
                index += 1;
                let lost_channel = !channels.contains(&channel);
                if i >= keep || lost_channel || cut.iter().any(|&(a, b)| (a..b).contains(&i)) {
                    return ControlFlow::Continue(());
                }
                written += 1;
                let header = MessageHeader {
                    channel_id: channel,
                    sequence,
                    log_time,
                    publish_time,
                };
                w.write_to_known_channel(&header, data)
            }
            Item::Metadata { name, metadata } => w.write_metadata(&Metadata {
                name: name.to_string(),
                metadata: metadata.clone(),
            }),
            Item::Attachment {
                name,
                media_type,
                log_time,
                create_time,
                data,
            } => w.attach(&Attachment {
                log_time,
                create_time,
                name: name.to_string(),
                media_type: media_type.to_string(),
                data: Cow::Borrowed(data),
            }),
            Item::Damaged { .. } => Ok(()),
        };
        match r {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                failure = Some(e);
                ControlFlow::Break(())
            }
        }
    });
    if let Some(e) = failure {
        return Err(mcap_err(e));
    }
    w.finish().map_err(mcap_err)?;
    let file = w
        .into_inner()
        .into_inner()
        .map_err(|e| io_err(e.into_error()))?;
    file.sync_all().map_err(io_err)?;
    Ok((file.metadata().map_err(io_err)?.len(), written))
}

/// The default output of `recover INPUT`: beside it, its name without the writer's
/// `.<pid>-<n>.partial` and with `.recovered.mcap` in place of `.mcap`
/// (`run.mcap.123-0.partial` -> `run.recovered.mcap`).
pub fn default_output(input: &Path) -> PathBuf {
    let name = input
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut base = name.as_str();
    if let Some(stem) = base.strip_suffix(".partial") {
        // `.<pid>-<n>` of the writer's temporary name
        if let Some((head, tag)) = stem.rsplit_once('.') {
            let writer_tag = tag.split_once('-').is_some_and(|(a, b)| {
                !a.is_empty()
                    && !b.is_empty()
                    && a.bytes().all(|c| c.is_ascii_digit())
                    && b.bytes().all(|c| c.is_ascii_digit())
            });
            base = if writer_tag { head } else { stem };
        } else {
            base = stem;
        }
    }
    let base = base.strip_suffix(".mcap").unwrap_or(base);
    let base = if base.is_empty() { "recording" } else { base };
    input.with_file_name(format!("{base}.recovered.mcap"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_output_drops_the_writers_partial_suffix() {
        let cases = [
            ("/d/run.mcap.4242-0.partial", "/d/run.recovered.mcap"),
            ("/d/run.mcap", "/d/run.recovered.mcap"),
            ("run.mcap.partial", "run.recovered.mcap"),
            ("/d/cut", "/d/cut.recovered.mcap"),
            ("/d/a.b-c.partial", "/d/a.b-c.recovered.mcap"),
        ];
        for (input, expected) in cases {
            assert_eq!(
                default_output(Path::new(input)),
                PathBuf::from(expected),
                "{input}"
            );
        }
    }
}
