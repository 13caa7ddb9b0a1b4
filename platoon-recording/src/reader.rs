//! Reading a recording from start to end, as far as it is intact: the file, what a scan finds
//! ([`Scan`], [`Break`], [`Skip`]) and what it hands on ([`Item`]); the scan itself is
//! [`crate::scan`].

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use crate::parts::split_parts_of;
pub use crate::scan::{scan, Break, Item, Scan, Skip};

/// A recording read whole: one file, or the parts of a split recording in order.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// The files (one, or `NAME_0.mcap`, `NAME_1.mcap`, ...).
    pub parts: Vec<PathBuf>,
    /// Each file's bytes.
    pub data: Vec<Vec<u8>>,
}

impl Recording {
    /// A split recording: more than one file.
    pub fn is_split(&self) -> bool {
        self.parts.len() > 1
    }

    /// Each file's bytes, in order.
    pub fn bytes(&self) -> Vec<&[u8]> {
        self.data.iter().map(Vec::as_slice).collect()
    }
}

/// Reads the recording `path`: the file, or every part of the split recording it names
/// ([`split_parts_of`]: `NAME.mcap` when only its parts exist, or any part).
pub fn read_recording(path: &Path) -> Result<Recording, ReadError> {
    let parts = split_parts_of(path).unwrap_or_else(|| vec![path.to_path_buf()]);
    let data = parts
        .iter()
        .map(|p| read_file(p))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Recording { parts, data })
}

/// Why a file cannot be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{}: no such file; expected an MCAP recording", .0.display())]
    Missing(PathBuf),
    #[error("{}: is a directory; expected an MCAP recording", .0.display())]
    Directory(PathBuf),
    #[error("{}: is {what}; expected an MCAP recording (a regular file)", .path.display())]
    NotRegular { path: PathBuf, what: &'static str },
    #[error("{}: cannot read: {source}", .path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: not an MCAP file ({why}); expected an MCAP recording", .path.display())]
    NotMcap { path: PathBuf, why: NotMcap },
}

/// Reads the file `path` whole, after checking that it is a regular file that starts with the
/// MCAP magic.
pub fn read_file(path: &Path) -> Result<Vec<u8>, ReadError> {
    use std::os::unix::fs::FileTypeExt;
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(ReadError::Missing(path.to_path_buf()))
        }
        Err(source) => {
            return Err(ReadError::Io {
                path: path.to_path_buf(),
                source,
            })
        }
    };
    let ft = meta.file_type();
    if ft.is_dir() {
        return Err(ReadError::Directory(path.to_path_buf()));
    }
    if !ft.is_file() {
        let what = if ft.is_fifo() {
            "a FIFO"
        } else if ft.is_socket() {
            "a socket"
        } else if ft.is_char_device() {
            "a character device"
        } else if ft.is_block_device() {
            "a block device"
        } else {
            "not a regular file"
        };
        return Err(ReadError::NotRegular {
            path: path.to_path_buf(),
            what,
        });
    }
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    check_magic(&bytes).map_err(|why| ReadError::NotMcap {
        path: path.to_path_buf(),
        why,
    })?;
    Ok(bytes)
}

/// Why bytes are not an MCAP file ([`check_magic`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NotMcap {
    #[error("the file is empty")]
    Empty,
    #[error("the file has only {0} bytes")]
    Short(usize),
    #[error("it does not start with the MCAP magic bytes")]
    NoMagic,
}

/// Whether `bytes` start like an MCAP file; the reason if not.
pub fn check_magic(bytes: &[u8]) -> Result<(), NotMcap> {
    if bytes.is_empty() {
        Err(NotMcap::Empty)
    } else if bytes.len() < mcap::MAGIC.len() {
        Err(NotMcap::Short(bytes.len()))
    } else if !bytes.starts_with(mcap::MAGIC) {
        Err(NotMcap::NoMagic)
    } else {
        Ok(())
    }
}

/// One channel of a recording and its messages.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    pub schema: String,
    pub message_encoding: String,
    pub messages: u64,
    /// log_time of the first and last message [ns].
    pub first_ns: Option<u64>,
    pub last_ns: Option<u64>,
}

impl ChannelInfo {
    /// Messages per second of log time (None for fewer than two messages or no time span).
    pub fn rate_hz(&self) -> Option<f64> {
        match (self.first_ns, self.last_ns) {
            (Some(a), Some(b)) if b > a && self.messages > 1 => {
                Some((self.messages - 1) as f64 / ((b - a) as f64 * 1e-9))
            }
            _ => None,
        }
    }
}

/// An attachment, without its data.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct AttachmentInfo {
    pub name: String,
    pub media_type: String,
    pub bytes: u64,
}

/// What `platoon info` shows: the file's records summed up.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct FileInfo {
    /// The MCAP header's profile: `ros2` for a `--profile ros2` recording, empty for the
    /// default profile (and for a file without a readable header).
    pub profile: String,
    pub scan: Scan,
    pub messages: u64,
    /// log_time of the first and last message [ns].
    pub first_ns: Option<u64>,
    pub last_ns: Option<u64>,
    pub channels: Vec<ChannelInfo>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    pub attachments: Vec<AttachmentInfo>,
    /// The text of the attachment `scenario.toml`, if any.
    #[serde(skip)]
    pub scenario_text: Option<String>,
}

impl FileInfo {
    /// Reads `bytes` ([`scan`]) and sums up what it holds.
    pub fn of(bytes: &[u8]) -> FileInfo {
        let mut info = FileInfo::default();
        let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
        let mut index: BTreeMap<u16, usize> = BTreeMap::new();
        let scan = scan(bytes, |item| {
            match item {
                Item::Schema { id, name, .. } => {
                    schemas.insert(id, name.to_string());
                }
                Item::Channel {
                    id,
                    schema_id,
                    topic,
                    message_encoding,
                    ..
                } => {
                    if let std::collections::btree_map::Entry::Vacant(e) = index.entry(id) {
                        e.insert(info.channels.len());
                        info.channels.push(ChannelInfo {
                            id,
                            topic: topic.to_string(),
                            schema: schemas.get(&schema_id).cloned().unwrap_or_default(),
                            message_encoding: message_encoding.to_string(),
                            messages: 0,
                            first_ns: None,
                            last_ns: None,
                        });
                    }
                }
                Item::Message {
                    channel, log_time, ..
                } => {
                    info.messages += 1;
                    info.first_ns = Some(info.first_ns.map_or(log_time, |t| t.min(log_time)));
                    info.last_ns = Some(info.last_ns.map_or(log_time, |t| t.max(log_time)));
                    if let Some(c) = index.get(&channel).map(|&i| &mut info.channels[i]) {
                        c.messages += 1;
                        c.first_ns = Some(c.first_ns.map_or(log_time, |t| t.min(log_time)));
                        c.last_ns = Some(c.last_ns.map_or(log_time, |t| t.max(log_time)));
                    }
                }
                Item::Metadata { name, metadata } => {
                    info.metadata.insert(name.to_string(), metadata.clone());
                }
                Item::Attachment {
                    name,
                    media_type,
                    data,
                    ..
                } => {
                    if name == "scenario.toml" {
                        info.scenario_text = Some(String::from_utf8_lossy(data).into_owned());
                    }
                    info.attachments.push(AttachmentInfo {
                        name: name.to_string(),
                        media_type: media_type.to_string(),
                        bytes: data.len() as u64,
                    });
                }
                Item::Damaged { .. } => {}
            }
            ControlFlow::Continue(())
        });
        info.scan = scan;
        info.profile = header_profile(bytes).unwrap_or_default().to_string();
        info
    }

    /// Sums up a recording in one file or in parts: the parts' messages, channels (by id;
    /// every part registers the same ones) and scans added up, the metadata, attachments and
    /// scenario of the first part (each part repeats them), without the record `split`.
    pub fn of_recording(recording: &Recording) -> FileInfo {
        let mut infos = recording.data.iter().map(|d| FileInfo::of(d));
        let Some(mut all) = infos.next() else {
            return FileInfo::default();
        };
        if !recording.is_split() {
            return all;
        }
        all.metadata.remove("split");
        for info in infos {
            all.messages += info.messages;
            all.first_ns = min_some(all.first_ns, info.first_ns);
            all.last_ns = all.last_ns.max(info.last_ns);
            for c in info.channels {
                match all.channels.iter_mut().find(|a| a.id == c.id) {
                    Some(a) => {
                        a.messages += c.messages;
                        a.first_ns = min_some(a.first_ns, c.first_ns);
                        a.last_ns = a.last_ns.max(c.last_ns);
                    }
                    None => all.channels.push(c),
                }
            }
            let (a, b) = (&mut all.scan, info.scan);
            a.file_bytes += b.file_bytes;
            a.intact_bytes += b.intact_bytes;
            a.chunks += b.chunks;
            for (k, v) in b.compression {
                *a.compression.entry(k).or_default() += v;
            }
            a.chunk_bytes += b.chunk_bytes;
            a.chunk_uncompressed_bytes += b.chunk_uncompressed_bytes;
            a.finished &= b.finished;
            a.chunk_indexes += b.chunk_indexes;
            if a.broke.is_none() {
                a.broke = b.broke;
            }
            a.skipped.extend(b.skipped);
            a.stopped |= b.stopped;
        }
        all
    }

    /// The messages of `topic`.
    pub fn count(&self, topic: &str) -> u64 {
        self.channels
            .iter()
            .filter(|c| c.topic == topic)
            .map(|c| c.messages)
            .sum()
    }

    /// Time from the first to the last message [s].
    pub fn duration_s(&self) -> f64 {
        match (self.first_ns, self.last_ns) {
            (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
            _ => 0.0,
        }
    }
}

/// The earlier of two optional times.
fn min_some(a: Option<u64>, b: Option<u64>) -> Option<u64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mcap::records::op;

    fn scan_all(bytes: &[u8]) -> (Scan, usize) {
        let mut items = 0;
        let s = scan(bytes, |_| {
            items += 1;
            ControlFlow::Continue(())
        });
        (s, items)
    }

    #[test]
    fn only_files_that_start_with_the_magic_are_mcap() {
        assert!(check_magic(b"").unwrap_err().to_string().contains("empty"));
        assert!(check_magic(&mcap::MAGIC[..4])
            .unwrap_err()
            .to_string()
            .contains("only 4 bytes"));
        assert!(check_magic(b"name = \"paper-sim\"\n").is_err());
        assert!(check_magic(mcap::MAGIC).is_ok());
    }

    #[test]
    fn a_file_cut_between_or_inside_records_says_where_it_breaks() {
        let mut bytes = mcap::MAGIC.to_vec();
        let (s, items) = scan_all(&bytes);
        assert_eq!(items, 0);
        let b = s.broke.expect("no data end, no summary");
        assert_eq!((b.offset, b.data_complete), (8, false));
        assert!(b.reason.contains("did not finish"), "{}", b.reason);

        // a chunk record that claims more bytes than there are
        bytes.push(op::CHUNK);
        bytes.extend(1000u64.to_le_bytes());
        bytes.extend([0u8; 100]);
        let (s, _) = scan_all(&bytes);
        let b = s.broke.unwrap();
        assert_eq!(b.offset, 8);
        assert!(
            b.reason.contains("inside a chunk record") && b.reason.contains("1000 bytes long, 100"),
            "{}",
            b.reason
        );
        assert_eq!(s.intact_bytes, 8);

        // half a record header
        let mut half = mcap::MAGIC.to_vec();
        half.extend([op::MESSAGE, 1, 0]);
        let b = scan_all(&half).0.broke.unwrap();
        assert!(
            b.reason.contains("inside a record header (3 of 9 bytes)"),
            "{}",
            b.reason
        );
    }

    #[test]
    fn regression_serde_json_reads_back_every_f64_bit_for_bit() {
        // The metrics recomputed from a recording equal the run's only if every number parses
        // back to the bits it was written from (serde_json's `float_roundtrip`).
        let mut x = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if !v.is_finite() {
                continue;
            }
            for v in [v, v * 1e-300, (x % 1_000_000) as f64 * 1e-7] {
                let text = serde_json::to_string(&v).unwrap();
                let back: f64 = serde_json::from_str(&text).unwrap();
                assert_eq!(back.to_bits(), v.to_bits(), "{text}");
            }
        }
    }
}

/// The `profile` of the header record that opens an MCAP file (`ros2` for a `--profile ros2`
/// recording, empty for the default one); `None` when the file does not start with a readable
/// header.
pub fn header_profile(bytes: &[u8]) -> Option<&str> {
    let record = bytes.get(mcap::MAGIC.len()..)?;
    if *record.first()? != mcap::records::op::HEADER {
        return None;
    }
    let len = u32::from_le_bytes(record.get(9..13)?.try_into().ok()?) as usize;
    std::str::from_utf8(record.get(13..13 + len)?).ok()
}

#[cfg(test)]
mod header_tests {
    use super::header_profile;

    #[test]
    fn the_header_profile_is_read_from_the_first_record() {
        for profile in ["", "ros2"] {
            let mut buf = Vec::new();
            let w = mcap::WriteOptions::new()
                .profile(profile)
                .create(std::io::Cursor::new(&mut buf))
                .unwrap();
            let mut w = w;
            w.finish().unwrap();
            drop(w);
            assert_eq!(header_profile(&buf), Some(profile));
        }
        assert_eq!(header_profile(b"\x89MCAP0\r\n"), None);
        assert_eq!(header_profile(b""), None);
    }
}
