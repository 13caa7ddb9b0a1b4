//! The MCAP recording of a platoon run. [`Recorder`] writes one: a [`StepSink`] that turns each
//! step into messages on the topics of `platoon_model::topics`, every one with its JSON Schema
//! in the file, and Foxglove's well-known schemas for the 3D scene, the transforms and the log.
//!
//! [`StepSink`]: platoon_model::sink::StepSink

mod writer;

pub use writer::{
    temp_path, ChannelSpec, RecordError, RecordSummary, Recorder, Tap, SCENE_KEYFRAME,
};
