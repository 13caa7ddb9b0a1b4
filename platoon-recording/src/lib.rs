//! The MCAP recording of a platoon run. [`Recorder`] writes one: a [`StepSink`] that turns each
//! step into messages on the topics of `platoon_model::topics`, every one with its schema in the
//! file: in the default [`Profile`] CDR for the per-vehicle streams and JSON (with Foxglove's
//! well-known schemas for the 3D scene, the transforms and the log) for the rest; in the `ros2`
//! profile CDR for every channel, with the ROS 2 types of `ros2_msgs`.
//!
//! Reading needs no process runtime: [`scan`] reads a file as far as it is intact (a
//! `.partial` or a truncated copy included) and says where it breaks, [`FileInfo`] sums it up,
//! [`replay`] plays its steps back to the same sinks a run feeds, and [`recover`] writes what
//! is intact as a finished, indexed file.
//!
//! [`StepSink`]: platoon_model::sink::StepSink

mod cdr;
mod parts;
mod reader;
mod recover;
mod replay;
mod ros2_bag;
mod ros2_msgs;
mod ros2_package;
mod scan;
mod writer;

pub use cdr::{
    decode_to_json as decode_cdr_to_json, ActuationRecord, CdrDecodeError, CdrMessage, CdrReader,
    CdrWriter, SensorRecord, MESSAGE_ENCODING as CDR_MESSAGE_ENCODING,
    SCHEMA_ENCODING as CDR_SCHEMA_ENCODING,
};
pub use parts::{part_path, split_parts_of};
pub use reader::{
    check_magic, read_file, read_recording, scan, AttachmentInfo, Break, ChannelInfo, FileInfo,
    Item, NotMcap, ReadError, Recording, Scan, Skip,
};
pub use recover::{default_output, recover, RecoverError, Recovery};
pub use replay::{
    identity, replay, replay_parts, DecodeError, DroppedStep, Identity, ReplayError, Replayed,
};
pub use ros2_bag::{write_ros2_mcap, Ros2Export, Ros2ExportError};
pub use ros2_msgs::{
    decode_event, decode_log, decode_to_default_json as decode_ros2_to_default_json, ros2_type_of,
    EventDecodeError, RclLog, SCENE_UPDATE_TYPE,
};
pub use ros2_package::{package_files as ros2_package_files, PACKAGE as ROS2_PACKAGE};
pub use writer::{
    glob_matches, parse_every, temp_path, ChannelSpec, ChunkCompression, Profile, RecordError,
    RecordSummary, Recorder, RecordingPlan, SelectionError, Split, Tap, TopicSelection,
    PROTECTED_TOPICS, SCENE_KEYFRAME,
};
