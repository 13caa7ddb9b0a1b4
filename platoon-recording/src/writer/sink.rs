//! Where a message goes once it is made: the MCAP file (if the run records to one) and the taps
//! that want it, each message serialized once into a reused buffer.

use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use mcap::{McapError, Writer};
use serde::Serialize;

use super::split::PartFile;
use super::{ChannelSpec, RecordError};
use crate::cdr::{CdrMessage, CdrWriter};

/// The MCAP writer (if the run records to a file), the taps, and what every message write
/// shares.
pub(super) struct Sink {
    pub(super) writer: Option<Writer<PartFile>>,
    /// The file being written (`FILE.partial`).
    pub(super) path: PathBuf,
    /// Reused JSON buffer.
    pub(super) buf: Vec<u8>,
    pub(super) messages: u64,
    pub(super) taps: Vec<Box<dyn Tap>>,
}

pub(super) struct Chan {
    /// Its index in the recorder's channel list ([`super::Recorder::channels`]).
    pub(super) index: usize,
    /// Its MCAP channel id.
    pub(super) id: u16,
    /// Messages offered to it (kept or not).
    pub(super) sequence: u32,
    /// Message bytes written to the file, before compression.
    pub(super) bytes: u64,
    /// Messages written to the file.
    pub(super) written: u64,
    /// The file keeps every this many messages (1 every one, 0 none: [`super::TopicSelection`]).
    pub(super) keep_every: u32,
}

impl Chan {
    /// True when message `sequence` (counted from 1) goes into the file.
    fn keeps(&self, sequence: u32) -> bool {
        match self.keep_every {
            0 => false,
            1 => true,
            n => (sequence - 1).is_multiple_of(n),
        }
    }
}

/// Somewhere else the messages of a recording go as they are made: the live view. A tap must
/// never block the run (it queues or drops).
pub trait Tap: Send {
    /// The recording's channels, once, before any message.
    fn attach(&mut self, channels: &[ChannelSpec]);
    /// Whether anyone wants the messages of channel `chan` now (they are encoded only then).
    fn wants(&self, chan: usize) -> bool;
    /// A message of channel `chan` at `log_time_ns`, in the channel's encoding.
    fn message(&mut self, chan: usize, log_time_ns: u64, data: &[u8]);
}

/// An MCAP error; an I/O error inside it (a full disk) is reported as itself.
pub(super) fn mcap_error(path: &Path, source: McapError) -> RecordError {
    match source {
        McapError::Io(source) => RecordError::Io {
            path: path.to_path_buf(),
            source,
        },
        source => RecordError::Mcap {
            path: path.to_path_buf(),
            source,
        },
    }
}

impl Sink {
    /// Writes to `writer` (if any), whose file is `path`; no tap yet.
    pub(super) fn new(writer: Option<Writer<PartFile>>, path: PathBuf) -> Sink {
        Sink {
            writer,
            path,
            buf: Vec::with_capacity(16 * 1024),
            messages: 0,
            taps: Vec::new(),
        }
    }

    /// Serializes `msg` into the reused buffer and writes it on `chan` at `ns`, to the file and
    /// to every tap that wants it (not serialized at all when neither does).
    pub(super) fn write<T: Serialize + ?Sized>(
        &mut self,
        chan: &mut Chan,
        ns: u64,
        what: &'static str,
        msg: &T,
    ) -> Result<(), RecordError> {
        let Some((kept, tapped)) = self.next_message(chan) else {
            return Ok(());
        };
        if let Err(source) = serde_json::to_writer(&mut self.buf, msg) {
            return Err(RecordError::Json {
                path: self.path.clone(),
                what,
                source,
            });
        }
        self.emit(chan, ns, kept, tapped)
    }

    /// Encodes `msg` as CDR into the reused buffer and writes it like [`Sink::write`].
    pub(super) fn write_cdr<T: CdrMessage>(
        &mut self,
        chan: &mut Chan,
        ns: u64,
        msg: &T,
    ) -> Result<(), RecordError> {
        self.write_with(chan, ns, |buf| msg.encode(&mut CdrWriter::new(buf)))
    }

    /// Writes the message `encode` appends to the (cleared) buffer like [`Sink::write`].
    pub(super) fn write_with(
        &mut self,
        chan: &mut Chan,
        ns: u64,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> Result<(), RecordError> {
        let Some((kept, tapped)) = self.next_message(chan) else {
            return Ok(());
        };
        encode(&mut self.buf);
        self.emit(chan, ns, kept, tapped)
    }

    /// Counts a message of `chan` and says whether the file keeps it and whether a tap wants
    /// it, with the buffer cleared for its encoding; `None` when neither takes it.
    fn next_message(&mut self, chan: &mut Chan) -> Option<(bool, bool)> {
        let offered = chan.sequence.wrapping_add(1);
        chan.sequence = offered;
        let kept = self.writer.is_some() && chan.keeps(offered);
        let tapped = self.taps.iter().any(|t| t.wants(chan.index));
        if !kept && !tapped {
            return None;
        }
        self.buf.clear();
        Some((kept, tapped))
    }

    /// Writes the message in the buffer to the file and to the taps that want it.
    fn emit(
        &mut self,
        chan: &mut Chan,
        ns: u64,
        kept: bool,
        tapped: bool,
    ) -> Result<(), RecordError> {
        if let Some(w) = self.writer.as_mut().filter(|_| kept) {
            chan.bytes += self.buf.len() as u64;
            chan.written += 1;
            self.messages += 1;
            let header = MessageHeader {
                channel_id: chan.id,
                // counts the messages in the file from 1, so a gap is a lost message
                sequence: chan.written as u32,
                log_time: ns,
                publish_time: ns,
            };
            if let Err(e) = w.write_to_known_channel(&header, &self.buf) {
                return Err(mcap_error(&self.path, e));
            }
        }
        if tapped {
            for t in self.taps.iter_mut().filter(|t| t.wants(chan.index)) {
                t.message(chan.index, ns, &self.buf);
            }
        }
        Ok(())
    }
}
