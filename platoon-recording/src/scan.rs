//! The linear scan of a recording.
//!
//! [`scan`] walks the records of an MCAP file in the order they were written and hands every
//! schema, channel, message, metadata record and attachment to a callback. It does not need the
//! summary section or the end magic: a `.partial` left by a killed writer, or a file cut short
//! by a full disk or a copy, is read up to its last complete record, and the [`Scan`] says
//! where and why the file breaks ([`Break`]). A chunk that is cut short is lost whole (the
//! writer writes each chunk in one piece), so everything before it is kept.
//!
//! Every length in the file is untrusted: a record is read only when the file holds it whole,
//! a chunk only when its declared uncompressed size is one its compressed bytes can hold, and
//! the records inside a chunk only as far as the chunk goes (the vendored reader's part,
//! `vendor/mcap/PATCH.md`). Corruption is told apart from truncation. A chunk whose framing is
//! intact but whose content is damaged (CRC, decompression, a record inside) is skipped whole
//! and reading goes on after it; a record whose length or opcode is damaged is skipped up to
//! the next chunk that reads whole ([`Skip`]). A length beyond the end of the file is a
//! truncation only when nothing readable follows and the file's end (footer and end magic) is
//! not there.

use std::ops::ControlFlow;

use mcap::read::ChunkReader;
use mcap::records::{op, ChunkHeader, Record};

use std::collections::BTreeMap;
use std::fmt;

/// One thing of a recording, in file order.
#[derive(Debug)]
pub enum Item<'a> {
    Schema {
        id: u16,
        name: &'a str,
        encoding: &'a str,
        data: &'a [u8],
    },
    Channel {
        id: u16,
        schema_id: u16,
        topic: &'a str,
        message_encoding: &'a str,
        metadata: &'a BTreeMap<String, String>,
    },
    Message {
        channel: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        data: &'a [u8],
    },
    Metadata {
        name: &'a str,
        metadata: &'a BTreeMap<String, String>,
    },
    Attachment {
        name: &'a str,
        media_type: &'a str,
        log_time: u64,
        create_time: u64,
        data: &'a [u8],
    },
    /// Damaged bytes from `offset` on were skipped ([`Scan::skipped`]): what follows does not
    /// continue what came before.
    Damaged { offset: u64 },
}

/// Where a file breaks and why.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Break {
    /// Byte offset of the record that could not be read (or of the end of the file).
    pub offset: u64,
    /// What was found there, for people.
    pub reason: String,
    /// The data section is whole (its `DataEnd` record was read): only the summary is damaged,
    /// no message is lost.
    pub data_complete: bool,
    /// The bytes there are damaged (an invalid record, a length beyond the file where the
    /// file's end is intact, bytes after the end magic), as opposed to a file that simply ends
    /// too early (truncated).
    pub corrupt: bool,
}

/// A damaged place that the scan went past: a chunk that cannot be unpacked (its framing is
/// intact, so the next record is where it ends), or damaged bytes up to the next readable
/// chunk.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Skip {
    /// Byte offset of the damaged record.
    pub offset: u64,
    /// Where reading went on.
    pub resumed_at: u64,
    pub reason: String,
    /// Chunks lost there (0 or 1).
    pub chunks: u64,
    /// Messages lost there, counted from the message indexes that follow a lost chunk (0 where
    /// no readable index tells).
    pub messages: u64,
}

impl fmt::Display for Skip {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "at byte {}: {}", self.offset, self.reason)
    }
}

impl fmt::Display for Break {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "at byte {}: {}", self.offset, self.reason)
    }
}

/// What a linear read of a file found.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct Scan {
    pub file_bytes: u64,
    /// Bytes from the start up to the end of the last record that was read whole.
    pub intact_bytes: u64,
    pub chunks: u64,
    /// Chunks per compression (`zstd`, `lz4`, `""` for none).
    pub compression: BTreeMap<String, u64>,
    /// Compressed and uncompressed bytes of the chunks read.
    pub chunk_bytes: u64,
    pub chunk_uncompressed_bytes: u64,
    /// The summary section and the end magic were read: the file is finished and indexed.
    pub finished: bool,
    /// Chunk indexes in the summary (0 for a file without summary).
    pub chunk_indexes: u64,
    /// `None` for a finished file.
    pub broke: Option<Break>,
    /// Damaged places the scan went past, in file order.
    pub skipped: Vec<Skip>,
    /// The callback asked to stop early.
    pub stopped: bool,
}

impl Scan {
    /// The file ends too early (and is not otherwise damaged where it ends).
    pub fn truncated(&self) -> bool {
        self.broke.as_ref().is_some_and(|b| !b.corrupt)
    }

    /// Something is wrong with the file: it breaks, or damaged places were skipped.
    pub fn damaged(&self) -> bool {
        self.broke.is_some() || !self.skipped.is_empty()
    }

    /// The file has corrupt bytes (skipped, or where it breaks).
    pub fn corrupt(&self) -> bool {
        !self.skipped.is_empty() || self.broke.as_ref().is_some_and(|b| b.corrupt)
    }

    /// Chunks and messages lost at the skipped places.
    pub fn lost(&self) -> (u64, u64) {
        self.skipped
            .iter()
            .fold((0, 0), |(c, m), s| (c + s.chunks, m + s.messages))
    }
}

/// Opcode, then the record length (u64, little-endian).
const RECORD_HEADER: usize = 9;
/// The footer record whole: header, summary start, summary offset start, summary CRC.
const FOOTER_RECORD: usize = RECORD_HEADER + 20;
/// The most a zstd stream expands: a block of 128 KiB costs at least 4 bytes (a 3-byte block
/// header and one RLE byte), so n compressed bytes hold at most 32768 n (plus one block).
const ZSTD_MAX_RATIO: u64 = 32 * 1024;
const ZSTD_BLOCK: u64 = 128 * 1024;
/// A record longer than this (1 TiB) is damage, never a record the file was cut inside.
const PLAUSIBLE_LENGTH: u64 = 1 << 40;

fn opcode_name(op: u8) -> String {
    let name = match op {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        other => return format!("unknown record (opcode 0x{other:02x})"),
    };
    name.to_string()
}

/// Opcodes MCAP reserves (0x00, 0x10 to 0x7f): no writer writes them, so one read is damage.
fn reserved(op: u8) -> bool {
    op == 0 || (0x10..0x80).contains(&op)
}

/// Hands one record's content to `on`; `Break` when `on` says so.
fn visit<'a>(
    record: &'a Record<'a>,
    on: &mut impl FnMut(Item<'_>) -> ControlFlow<()>,
) -> ControlFlow<()> {
    let item = match record {
        Record::Schema { header, data } => Item::Schema {
            id: header.id,
            name: &header.name,
            encoding: &header.encoding,
            data,
        },
        Record::Channel(c) => Item::Channel {
            id: c.id,
            schema_id: c.schema_id,
            topic: &c.topic,
            message_encoding: &c.message_encoding,
            metadata: &c.metadata,
        },
        Record::Message { header, data } => Item::Message {
            channel: header.channel_id,
            sequence: header.sequence,
            log_time: header.log_time,
            publish_time: header.publish_time,
            data,
        },
        Record::Metadata(m) => Item::Metadata {
            name: &m.name,
            metadata: &m.metadata,
        },
        Record::Attachment { header, data, .. } => Item::Attachment {
            name: &header.name,
            media_type: &header.media_type,
            log_time: header.log_time,
            create_time: header.create_time,
            data,
        },
        _ => return ControlFlow::Continue(()),
    };
    on(item)
}

/// Why a chunk's declared sizes are impossible, if they are: an uncompressed chunk holds
/// exactly its bytes, a zstd chunk at most [`ZSTD_MAX_RATIO`] times them.
fn implausible_sizes(header: &ChunkHeader, data: &[u8]) -> Option<String> {
    let (declared, held) = (header.uncompressed_size, data.len() as u64);
    let most = match header.compression.as_str() {
        "" => held,
        "zstd" => held
            .saturating_mul(ZSTD_MAX_RATIO)
            .saturating_add(ZSTD_BLOCK),
        _ => return None,
    };
    (declared > most).then(|| {
        let how = if header.compression.is_empty() {
            "uncompressed"
        } else {
            "of zstd"
        };
        format!(
            "a chunk declares {declared} uncompressed bytes; its {held} bytes {how} hold at most {most}"
        )
    })
}

/// The records of a chunk, unpacked whole (a damaged chunk gives nothing rather than half a
/// chunk), or why it cannot be read.
fn unpack<'d>(header: &ChunkHeader, data: &'d [u8]) -> Result<Vec<Record<'d>>, String> {
    if let Some(why) = implausible_sizes(header, data) {
        return Err(why);
    }
    let reader = ChunkReader::new(header.clone(), data)
        .map_err(|e| format!("a chunk cannot be read: {e}"))?;
    reader
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| format!("a chunk cannot be unpacked: {e}"))
}

/// Reads `bytes` (a whole MCAP file, or its first part) record by record and hands every
/// schema, channel, message, metadata and attachment to `on`, in file order, chunks unpacked.
/// Goes past damaged chunks and records where a readable chunk follows ([`Scan::skipped`],
/// with an [`Item::Damaged`] to `on`); stops where the file ends or nothing readable follows,
/// and says where in [`Scan::broke`]. `bytes` must start with the magic
/// ([`crate::check_magic`]).
pub fn scan(bytes: &[u8], mut on: impl FnMut(Item<'_>) -> ControlFlow<()>) -> Scan {
    let magic = mcap::MAGIC.len();
    let mut scanner = Scanner {
        bytes,
        s: Scan {
            file_bytes: bytes.len() as u64,
            intact_bytes: magic.min(bytes.len()) as u64,
            ..Scan::default()
        },
        data_end: false,
        counting_lost: false,
        end_intact: end_intact(bytes),
    };
    let mut pos = magic;
    while let Some(end) = scanner.record(pos, &mut on) {
        pos = end;
    }
    scanner.s
}

/// The file ends with a footer record and the end magic: it was finished, so a record that
/// runs past the end is damage, not a cut.
fn end_intact(bytes: &[u8]) -> Option<usize> {
    let magic = mcap::MAGIC.len();
    let footer = bytes.len().checked_sub(magic + FOOTER_RECORD)?;
    let ok = footer >= magic
        && bytes.ends_with(mcap::MAGIC)
        && bytes[footer] == op::FOOTER
        && bytes[footer + 1..footer + RECORD_HEADER] == 20u64.to_le_bytes();
    ok.then_some(footer)
}

/// What [`Scanner::frame`] found at a position.
enum Frame<'b> {
    /// A record the file holds whole.
    Whole(u8, &'b [u8]),
    /// The file ends there (the break is set).
    End,
    /// Not a record: a reserved opcode, or a length beyond the file (`cut`: what it is if
    /// the file simply ends inside it).
    Bad { reason: String, cut: Option<String> },
}

/// The state of a [`scan`]: what it found so far and whether it is past the data section.
struct Scanner<'b> {
    bytes: &'b [u8],
    s: Scan,
    /// The `DataEnd` record was read: what follows is the summary section.
    data_end: bool,
    /// A chunk was lost: the message indexes that follow count its messages.
    counting_lost: bool,
    /// The offset of the footer, when the file ends with one and the end magic.
    end_intact: Option<usize>,
}

impl<'b> Scanner<'b> {
    /// The file breaks at `offset`.
    fn broke(&mut self, offset: usize, reason: String, corrupt: bool) {
        self.s.broke = Some(Break {
            offset: offset as u64,
            reason,
            data_complete: self.data_end,
            corrupt,
        });
    }

    /// Damage at `offset`, skipped up to `resumed_at`.
    fn skip(
        &mut self,
        offset: usize,
        resumed_at: usize,
        reason: String,
        chunk: bool,
        on: &mut impl FnMut(Item<'_>) -> ControlFlow<()>,
    ) -> Option<usize> {
        self.s.skipped.push(Skip {
            offset: offset as u64,
            resumed_at: resumed_at as u64,
            reason,
            chunks: u64::from(chunk),
            messages: 0,
        });
        self.counting_lost = chunk;
        let item = Item::Damaged {
            offset: offset as u64,
        };
        if on(item).is_break() {
            self.s.stopped = true;
            return None;
        }
        Some(resumed_at)
    }

    /// Reads the record at `pos` and hands on what it holds; the end of the record, or `None`
    /// when the scan ends there (the file breaks, finishes, or `on` stops it).
    fn record(
        &mut self,
        pos: usize,
        on: &mut impl FnMut(Item<'_>) -> ControlFlow<()>,
    ) -> Option<usize> {
        let (opcode, body) = match self.frame(pos) {
            Frame::Whole(opcode, body) => (opcode, body),
            Frame::End => return None,
            Frame::Bad { reason, cut } => return self.resync(pos, reason, cut, on),
        };
        let end = pos + RECORD_HEADER + body.len();
        let record = match mcap::parse_record(opcode, body) {
            Ok(r) => r,
            Err(e) => {
                let reason = format!("a {} record cannot be read: {e}", opcode_name(opcode));
                return self.resync(pos, reason, None, on);
            }
        };
        match &record {
            Record::Chunk { header, data } => {
                self.counting_lost = false;
                match unpack(header, data) {
                    Ok(inner) => self.chunk(end, header, &inner, on)?,
                    Err(reason) => return self.skip(pos, end, reason, true, on),
                }
            }
            Record::MessageIndex(index) => {
                if self.counting_lost {
                    let lost = self.s.skipped.last_mut().expect("a lost chunk");
                    lost.messages += index.records.len() as u64;
                }
            }
            Record::DataEnd(_) => {
                self.counting_lost = false;
                self.data_end = true;
            }
            Record::ChunkIndex(_) => self.s.chunk_indexes += 1,
            Record::Footer(_) => {
                self.footer(end);
                return None;
            }
            // In the summary, schemas and channels repeat those of the data section.
            _ if self.data_end => {}
            r => self.hand_on(r, end, on)?,
        }
        self.s.intact_bytes = end as u64;
        Some(end)
    }

    /// The opcode and the body of the record at `pos`, if the file holds it whole.
    fn frame(&mut self, pos: usize) -> Frame<'b> {
        let bytes = self.bytes;
        let left = bytes.len().saturating_sub(pos);
        if left == 0 {
            let reason = if self.data_end {
                "the file ends inside the summary section, before its footer (every message is there)"
            } else {
                "the file ends here, between two records: it has no data end record, summary or end magic (the writer did not finish it)"
            };
            self.broke(pos, reason.to_string(), false);
            return Frame::End;
        }
        if left < RECORD_HEADER {
            let summary = if self.data_end {
                " in the summary section"
            } else {
                ""
            };
            let reason = format!(
                "the file ends inside a record header ({left} of {RECORD_HEADER} bytes){summary}"
            );
            // after the footer's place there is only the end magic: a misread that ran there
            let corrupt = self.end_intact.is_some();
            self.broke(pos, reason, corrupt);
            return Frame::End;
        }
        let opcode = bytes[pos];
        if reserved(opcode) {
            let reason = format!("no record starts here (reserved opcode 0x{opcode:02x})");
            return Frame::Bad { reason, cut: None };
        }
        let mut len = [0u8; 8];
        len.copy_from_slice(&bytes[pos + 1..pos + RECORD_HEADER]);
        let len = u64::from_le_bytes(len);
        let available = (left - RECORD_HEADER) as u64;
        if len > available {
            let name = opcode_name(opcode);
            let reason = format!("a {name} record is {len} bytes long, only {available} follow");
            // a length no writer writes is damage even where the file may end inside it
            let cut = (len < PLAUSIBLE_LENGTH).then(|| {
                format!(
                    "the file ends inside a {name} record: it is {len} bytes long, {available} are there"
                )
            });
            return Frame::Bad { reason, cut };
        }
        let body_start = pos + RECORD_HEADER;
        Frame::Whole(opcode, &bytes[body_start..body_start + len as usize])
    }

    /// The record at `pos` is damaged (`reason`): reading goes on at the next chunk that reads
    /// whole, or at the data end record the footer points to; with neither, the file breaks
    /// here, truncated (`cut`, the reason then) if the record may simply be cut and the file's
    /// end is missing.
    fn resync(
        &mut self,
        pos: usize,
        reason: String,
        cut: Option<String>,
        on: &mut impl FnMut(Item<'_>) -> ControlFlow<()>,
    ) -> Option<usize> {
        let chunk = self.bytes[pos] == op::CHUNK;
        if let Some(at) = self.next_readable(pos + 1) {
            let reason = format!("{reason}; bytes {pos} to {at} skipped");
            return self.skip(pos, at, reason, chunk, on);
        }
        match cut.filter(|_| self.end_intact.is_none()) {
            Some(cut) => self.broke(pos, cut, false),
            None => self.broke(pos, reason, true),
        }
        None
    }

    /// The first place after `from` where reading can go on: a chunk that reads whole, or
    /// the data end record before the summary the footer points to.
    fn next_readable(&self, from: usize) -> Option<usize> {
        let bytes = self.bytes;
        let data_end = self.summary_data_end().filter(|&d| d >= from);
        let limit = data_end.unwrap_or(bytes.len());
        let chunk = (from..limit.saturating_sub(RECORD_HEADER)).find(|&at| {
            if bytes[at] != op::CHUNK {
                return false;
            }
            let len = u64::from_le_bytes(bytes[at + 1..at + RECORD_HEADER].try_into().unwrap());
            let body = at + RECORD_HEADER;
            if len > (bytes.len() - body) as u64 {
                return false;
            }
            match mcap::parse_record(op::CHUNK, &bytes[body..body + len as usize]) {
                Ok(Record::Chunk { header, data }) => unpack(&header, &data).is_ok(),
                _ => false,
            }
        });
        chunk.or(data_end)
    }

    /// The data end record just before the summary section that an intact footer points to.
    fn summary_data_end(&self) -> Option<usize> {
        let footer = self.end_intact?;
        let b = self.bytes;
        let start = u64::from_le_bytes(b[footer + 9..footer + 17].try_into().unwrap());
        let start = usize::try_from(start).ok().filter(|&s| s <= footer)?;
        let data_end = start.checked_sub(RECORD_HEADER + 4)?;
        let ok = b[data_end] == op::DATA_END
            && b[data_end + 1..data_end + RECORD_HEADER] == 4u64.to_le_bytes();
        ok.then_some(data_end)
    }

    /// The chunk ending at `end` was unpacked into `inner`: counts it and hands on its records;
    /// `None` when the scan ends here.
    fn chunk(
        &mut self,
        end: usize,
        header: &ChunkHeader,
        inner: &[Record<'_>],
        on: &mut impl FnMut(Item<'_>) -> ControlFlow<()>,
    ) -> Option<()> {
        let s = &mut self.s;
        s.chunks += 1;
        *s.compression.entry(header.compression.clone()).or_default() += 1;
        s.chunk_bytes += header.compressed_size;
        s.chunk_uncompressed_bytes += header.uncompressed_size;
        for r in inner {
            self.hand_on(r, end, on)?;
        }
        Some(())
    }

    /// Hands `record` to `on`; `None` when `on` stops the scan (the record ending at `end`
    /// counts as read).
    fn hand_on(
        &mut self,
        record: &Record<'_>,
        end: usize,
        on: &mut impl FnMut(Item<'_>) -> ControlFlow<()>,
    ) -> Option<()> {
        if visit(record, on).is_break() {
            self.s.intact_bytes = end as u64;
            self.s.stopped = true;
            return None;
        }
        Some(())
    }

    /// The footer ends at `end`: the end magic must follow, and nothing after it.
    fn footer(&mut self, end: usize) {
        let magic = mcap::MAGIC.len();
        self.s.intact_bytes = end as u64;
        let tail = &self.bytes[end..];
        if tail.len() < magic || &tail[..magic] != mcap::MAGIC {
            let reason = "the file ends after the footer without the end magic".to_string();
            let corrupt = tail.len() >= magic;
            self.broke(end, reason, corrupt);
        } else if tail.len() > magic {
            let reason = format!("{} bytes follow the end magic", tail.len() - magic);
            self.broke(end + magic, reason, true);
        } else {
            self.s.intact_bytes = self.bytes.len() as u64;
            self.s.finished = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    /// A finished file of three messages, one chunk each (`compression`), and where each
    /// chunk record starts: the first holds the channel, the others a message each.
    fn three_chunks(compression: Option<mcap::Compression>) -> (Vec<u8>, Vec<usize>) {
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = mcap::WriteOptions::new()
            .compression(compression)
            .chunk_size(Some(1))
            .create(&mut out)
            .unwrap();
        let channel = Arc::new(mcap::Channel {
            id: 1,
            topic: "/t".into(),
            schema: None,
            message_encoding: "json".into(),
            metadata: Default::default(),
        });
        for n in 0..3u32 {
            let data = format!("{{\"n\": {n}}}").repeat(8);
            w.write(&mcap::Message {
                channel: channel.clone(),
                sequence: n,
                log_time: u64::from(n),
                publish_time: u64::from(n),
                data: std::borrow::Cow::Owned(data.into_bytes()),
            })
            .unwrap();
        }
        w.finish().unwrap();
        drop(w);
        let bytes = out.into_inner();
        let mut chunks = Vec::new();
        let mut pos = 8;
        while pos + 9 <= bytes.len() {
            let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
            if bytes[pos] == op::CHUNK {
                chunks.push(pos);
            }
            pos += 9 + len;
        }
        (bytes, chunks)
    }

    fn messages(bytes: &[u8]) -> (Scan, Vec<u32>) {
        let mut seen = Vec::new();
        let s = scan(bytes, |item| {
            if let Item::Message { sequence, .. } = item {
                seen.push(sequence);
            }
            ControlFlow::Continue(())
        });
        (s, seen)
    }

    /// Offset of the records (after the header) of the chunk at `pos`.
    fn records_of(bytes: &[u8], pos: usize) -> usize {
        let body = pos + RECORD_HEADER;
        let c = u32::from_le_bytes(bytes[body + 28..body + 32].try_into().unwrap()) as usize;
        body + 40 + c
    }

    #[test]
    fn a_record_length_beyond_the_file_is_corruption_not_an_allocation() {
        // inside an uncompressed chunk: the first record's length (the channel) rewritten
        for len in [u64::MAX - 3, 3_544_385_881_676_325_482, 1 << 40] {
            let (mut bytes, chunks) = three_chunks(None);
            let at = records_of(&bytes, chunks[0]) + 1;
            bytes[at..at + 8].copy_from_slice(&len.to_le_bytes());
            let (s, seen) = messages(&bytes);
            assert_eq!(s.skipped.len(), 1, "{len}: {s:?}");
            assert!(s.skipped[0].reason.contains("middle of a record"), "{s:?}");
            // the channel was in the lost chunk: the messages have none, but are read
            assert_eq!(seen, [0, 1, 2], "{len}");
            assert!(s.finished && s.corrupt() && !s.truncated());
        }
        // a top-level record whose length runs past the end of a finished file
        let (mut bytes, chunks) = three_chunks(None);
        bytes[chunks[2] + 1..chunks[2] + 9].copy_from_slice(&(u64::MAX / 2).to_le_bytes());
        let (s, seen) = messages(&bytes);
        assert_eq!(seen, [0, 2], "{s:?}");
        assert_eq!(s.skipped[0].offset, chunks[2] as u64);
        assert_eq!(s.skipped[0].resumed_at, chunks[3] as u64);
        assert!(s.corrupt() && !s.truncated());
    }

    #[test]
    fn a_zstd_chunk_that_declares_more_than_it_holds_is_corruption_not_an_allocation() {
        let (mut bytes, chunks) = three_chunks(Some(mcap::Compression::Zstd));
        let size = chunks[2] + RECORD_HEADER + 16;
        bytes[size..size + 8].copy_from_slice(&(1u64 << 62).to_le_bytes());
        let (s, seen) = messages(&bytes);
        assert_eq!(seen, [0, 2], "{s:?}");
        assert!(s.skipped[0].reason.contains("hold at most"), "{s:?}");
    }

    #[test]
    fn a_chunk_whose_crc_fails_is_skipped_and_reading_goes_on() {
        let (mut bytes, chunks) = three_chunks(None);
        // a byte of the message's data in the middle chunk
        let at = chunks[3] - 60;
        bytes[at] ^= 0x20;
        let (s, seen) = messages(&bytes);
        assert_eq!(seen, [0, 2], "{s:?}");
        let k = &s.skipped[0];
        assert!(k.reason.contains("CRC"), "{k:?}");
        assert_eq!((k.chunks, k.messages), (1, 1), "{k:?}");
        assert_eq!(s.lost(), (1, 1));
        assert!(s.finished && s.broke.is_none() && s.corrupt() && !s.truncated());
    }

    #[test]
    fn a_file_cut_inside_a_chunk_is_truncated_not_corrupt() {
        let (bytes, chunks) = three_chunks(Some(mcap::Compression::Zstd));
        let (s, seen) = messages(&bytes[..chunks[3] + 20]);
        assert_eq!(seen, [0, 1]);
        assert!(s.truncated() && !s.corrupt(), "{s:?}");
        assert!(s
            .broke
            .unwrap()
            .reason
            .contains("ends inside a chunk record"));
    }

    #[test]
    fn a_string_length_beyond_its_record_is_corruption_not_an_allocation() {
        let (mut bytes, chunks) = three_chunks(None);
        // the channel's topic length: channel id (2), schema id (2), then the topic's length
        let at = records_of(&bytes, chunks[0]) + RECORD_HEADER + 4;
        bytes[at..at + 4].copy_from_slice(&0xffff_fff0u32.to_le_bytes());
        let (s, seen) = messages(&bytes);
        assert_eq!(seen, [0, 1, 2], "{s:?}");
        assert!(s.skipped[0].reason.contains("cannot be unpacked"), "{s:?}");
        assert_eq!(s.lost(), (1, 0));
    }
}
