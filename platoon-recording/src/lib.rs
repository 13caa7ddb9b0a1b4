//! The MCAP recording of a platoon run. [`Recorder`] writes one: a [`StepSink`] that turns each
//! step into messages on the topics of `platoon_model::topics`, every one with its JSON Schema
//! in the file, and Foxglove's well-known schemas for the 3D scene, the transforms and the log.
//!
//! [`StepSink`]: platoon_model::sink::StepSink

mod cdr;
mod writer;

pub use cdr::{
    decode_to_json as decode_cdr_to_json, ActuationRecord, CdrDecodeError, CdrMessage, CdrReader,
    CdrWriter, SensorRecord, MESSAGE_ENCODING as CDR_MESSAGE_ENCODING,
    SCHEMA_ENCODING as CDR_SCHEMA_ENCODING,
};

pub use writer::{
    temp_path, ChannelSpec, RecordError, RecordSummary, Recorder, Tap, SCENE_KEYFRAME,
};
