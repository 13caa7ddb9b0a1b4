//! The Foxglove messages of a recording (field names and nesting of the vendored JSON schemas):
//! `/scene` (`foxglove.SceneUpdate`), `/tf` (`foxglove.FrameTransform`) and `/log`
//! (`foxglove.Log`), and what [`Recorder::scene`] sends when. In the `ros2` profile the same
//! messages are CDR: `/scene` as `foxglove_msgs/msg/SceneUpdate` (its JSON converted by the one
//! encoder `export --ros2` uses too, `ros2_msgs::encode_scene_json`; a `/scene` message goes out
//! about every 50 ms, not every step), `/tf` as `tf2_msgs/msg/TFMessage`.

use std::borrow::Cow;

use platoon_model::TruthSample;
use serde::ser::{SerializeSeq, Serializer};
use serde::Serialize;

use super::{time_ns, Profile, RecordError, Recorder};
use crate::cdr::CdrWriter;

/// The leader path of `/scene` gets a new point once the leader is this far from the last one [m].
const PATH_STEP: f64 = 0.05;
/// Vehicle box of `/scene` (length, width, height) [m].
const VEHICLE_SIZE: (f64, f64, f64) = (0.3, 0.2, 0.1);
/// The vehicle entities of `/scene` are sent again this often [s].
pub const SCENE_KEYFRAME: f64 = 1.0;

impl Recorder {
    /// `/scene` (`foxglove.SceneUpdate`) and `/tf` (`foxglove.FrameTransform` `world` ->
    /// `vehicle_<i>` per vehicle), at `truth.t`; the caller decides how often (~every 50 ms).
    ///
    /// What does not change is not sent again, so the scene grows linearly with the run: the
    /// vehicles are boxes frame-locked to their `vehicle_<i>` frames (only `/tf` moves them),
    /// sent with the first update and again every [`SCENE_KEYFRAME`] seconds (for a viewer that
    /// starts in the middle); the leader's path goes out as segments of the new points only,
    /// each its own entity (`leader_path/<n>`, kept forever), so the whole path stays drawn.
    pub fn scene(&mut self, truth: &TruthSample) -> Result<(), RecordError> {
        if let Some(leader) = truth.vehicles.iter().find(|v| v.id == 0) {
            let last = self.path_tail.last();
            let moved = last.is_none_or(|p| (leader.x - p[0]).hypot(leader.y - p[1]) > PATH_STEP);
            if moved && leader.x.is_finite() && leader.y.is_finite() {
                self.path_tail.push([leader.x, leader.y]);
            }
        }
        let ns = time_ns(truth.t);
        let timestamp = Time::from_ns(ns);
        let vehicles = self
            .vehicles_sent
            .is_none_or(|sent| truth.t - sent >= SCENE_KEYFRAME - 1e-9);
        let segment = self.path_tail.len() >= 2;
        if vehicles || segment {
            let segment_id = format!("leader_path/{}", self.path_segments);
            let update = SceneUpdate {
                deletions: [],
                entities: Entities {
                    timestamp,
                    vehicles: if vehicles { &truth.vehicles } else { &[] },
                    frames: &self.frames,
                    labels: &self.labels,
                    segment: segment.then_some((segment_id.as_str(), self.path_tail.as_slice())),
                },
            };
            let chan = &mut self.chans[self.scene_ch];
            match self.profile {
                Profile::Default => self.sink.write(chan, ns, "scene", &update)?,
                Profile::Ros2 => {
                    let json =
                        serde_json::to_value(&update).map_err(|source| RecordError::Json {
                            path: self.sink.path.clone(),
                            what: "scene",
                            source,
                        })?;
                    self.sink.write_with(chan, ns, |buf| {
                        crate::ros2_msgs::encode_scene_json(&json, buf)
                            .expect("the recorder's own scene has every field of SceneUpdate")
                    })?
                }
            }
            if vehicles {
                self.vehicles_sent = Some(truth.t);
            }
            if segment {
                self.path_segments += 1;
                let last = *self.path_tail.last().expect("two points");
                self.path_tail.clear();
                self.path_tail.push(last);
            }
        }
        for v in &truth.vehicles {
            let child = name_of(&self.frames, v.id, "vehicle_");
            let tf = FrameTransform {
                timestamp,
                parent_frame_id: "world",
                child_frame_id: &child,
                translation: Vec3 {
                    x: v.x,
                    y: v.y,
                    z: 0.0,
                },
                rotation: Quat::yaw(v.theta),
            };
            let chan = &mut self.chans[self.tf_ch];
            match self.profile {
                Profile::Default => self.sink.write(chan, ns, "tf", &tf)?,
                Profile::Ros2 => self.sink.write_with(chan, ns, |buf| {
                    let (t, r) = (tf.translation, tf.rotation);
                    crate::ros2_msgs::encode_tf(
                        &mut CdrWriter::new(buf),
                        ns,
                        tf.parent_frame_id,
                        tf.child_frame_id,
                        [t.x, t.y, t.z],
                        [r.x, r.y, r.z, r.w],
                    )
                })?,
            }
        }
        Ok(())
    }
}

/// `time` of the Foxglove schemas; also their `duration` (then 0 = forever).
#[derive(Serialize, Clone, Copy, Default)]
pub(super) struct Time {
    pub(super) sec: u64,
    pub(super) nsec: u32,
}

impl Time {
    pub(super) fn from_ns(ns: u64) -> Time {
        Time {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Serialize)]
pub(super) struct LogMsg<'a> {
    pub(super) timestamp: Time,
    pub(super) level: u8,
    pub(super) message: &'a str,
    pub(super) name: &'a str,
    pub(super) file: &'a str,
    pub(super) line: u32,
}

#[derive(Serialize, Clone, Copy)]
struct Vec3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize, Clone, Copy)]
struct Quat {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

impl Quat {
    const IDENTITY: Quat = Quat {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// Rotation by `theta` about z.
    fn yaw(theta: f64) -> Quat {
        let (s, c) = (0.5 * theta).sin_cos();
        Quat {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }
}

#[derive(Serialize, Clone, Copy)]
struct Pose {
    position: Vec3,
    orientation: Quat,
}

#[derive(Serialize, Clone, Copy)]
struct Color {
    r: f64,
    g: f64,
    b: f64,
    a: f64,
}

const LEADER_COLOR: Color = Color {
    r: 0.90,
    g: 0.25,
    b: 0.20,
    a: 1.0,
};
const FOLLOWER_COLOR: Color = Color {
    r: 0.20,
    g: 0.50,
    b: 0.90,
    a: 1.0,
};
const PATH_COLOR: Color = Color {
    r: 0.90,
    g: 0.25,
    b: 0.20,
    a: 0.6,
};
const LABEL_COLOR: Color = Color {
    r: 1.0,
    g: 1.0,
    b: 1.0,
    a: 1.0,
};

#[derive(Serialize)]
struct FrameTransform<'a> {
    timestamp: Time,
    parent_frame_id: &'a str,
    child_frame_id: &'a str,
    translation: Vec3,
    rotation: Quat,
}

#[derive(Serialize)]
struct SceneUpdate<'a> {
    deletions: [(); 0],
    entities: Entities<'a>,
}

/// The entities of one `/scene` message: the vehicles (if any) and a new path segment (if any).
struct Entities<'a> {
    timestamp: Time,
    vehicles: &'a [platoon_model::VehicleTruth],
    frames: &'a [String],
    labels: &'a [String],
    /// (entity id, points).
    segment: Option<(&'a str, &'a [[f64; 2]])>,
}

/// A primitive array of a `SceneEntity` holding zero or one element.
struct Prims<T>(Option<T>);

impl<T: Serialize> Serialize for Prims<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.0.iter())
    }
}

#[derive(Serialize)]
struct KeyValue<'a> {
    key: &'a str,
    value: &'a str,
}

#[derive(Serialize)]
struct Cube {
    pose: Pose,
    size: Vec3,
    color: Color,
}

#[derive(Serialize)]
struct Text<'a> {
    pose: Pose,
    billboard: bool,
    font_size: f64,
    scale_invariant: bool,
    color: Color,
    text: &'a str,
}

#[derive(Serialize)]
struct Line<'a> {
    /// 0 = LINE_STRIP.
    #[serde(rename = "type")]
    kind: u8,
    pose: Pose,
    thickness: f64,
    scale_invariant: bool,
    points: Points<'a>,
    color: Color,
    colors: [(); 0],
    indices: [(); 0],
}

struct Points<'a>(&'a [[f64; 2]]);

impl Serialize for Points<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.0.iter().map(|p| Vec3 {
            x: p[0],
            y: p[1],
            z: 0.0,
        }))
    }
}

/// A `foxglove.SceneEntity`: every array field present, unused ones empty.
#[derive(Serialize)]
struct Entity<'a> {
    timestamp: Time,
    frame_id: &'a str,
    id: &'a str,
    lifetime: Time,
    frame_locked: bool,
    metadata: [KeyValue<'a>; 1],
    arrows: [(); 0],
    cubes: Prims<Cube>,
    spheres: [(); 0],
    cylinders: [(); 0],
    lines: Prims<Line<'a>>,
    triangles: [(); 0],
    texts: Prims<Text<'a>>,
    models: [(); 0],
}

/// `names[id]`, or `<prefix><id>` for an id beyond the platoon.
fn name_of<'a>(names: &'a [String], id: u32, prefix: &str) -> Cow<'a, str> {
    match names.get(id as usize) {
        Some(n) => Cow::Borrowed(n.as_str()),
        None => Cow::Owned(format!("{prefix}{id}")),
    }
}

impl Serialize for Entities<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(self.count()))?;
        self.each(|e| seq.serialize_element(e))?;
        seq.end()
    }
}

impl Entities<'_> {
    fn count(&self) -> usize {
        self.vehicles.len() + usize::from(self.segment.is_some())
    }

    /// Hands each entity to `f`, in order: the vehicles, then the path segment.
    fn each<E>(&self, mut f: impl FnMut(&Entity<'_>) -> Result<(), E>) -> Result<(), E> {
        let origin = Pose {
            position: Vec3 {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            },
            orientation: Quat::IDENTITY,
        };
        let lifted = |z: f64| Pose {
            position: Vec3 { x: 0.0, y: 0.0, z },
            orientation: Quat::IDENTITY,
        };
        for v in self.vehicles {
            let id = name_of(self.frames, v.id, "vehicle_");
            let label = name_of(self.labels, v.id, "");
            let leader = v.id == 0;
            let (l, w, h) = VEHICLE_SIZE;
            // in its own frame, which `/tf` moves: sent once, drawn forever
            f(&Entity {
                timestamp: self.timestamp,
                frame_id: &id,
                id: &id,
                lifetime: Time::default(),
                frame_locked: true,
                metadata: [KeyValue {
                    key: "role",
                    value: if leader { "leader" } else { "follower" },
                }],
                arrows: [],
                cubes: Prims(Some(Cube {
                    pose: lifted(0.5 * h),
                    size: Vec3 { x: l, y: w, z: h },
                    color: if leader { LEADER_COLOR } else { FOLLOWER_COLOR },
                })),
                spheres: [],
                cylinders: [],
                lines: Prims(None),
                triangles: [],
                texts: Prims(Some(Text {
                    pose: lifted(h + 0.1),
                    billboard: true,
                    font_size: 14.0,
                    scale_invariant: true,
                    color: LABEL_COLOR,
                    text: &label,
                })),
                models: [],
            })?;
        }
        if let Some((id, points)) = self.segment {
            f(&Entity {
                timestamp: self.timestamp,
                frame_id: "world",
                id,
                lifetime: Time::default(),
                frame_locked: false,
                metadata: [KeyValue {
                    key: "role",
                    value: "path",
                }],
                arrows: [],
                cubes: Prims(None),
                spheres: [],
                cylinders: [],
                lines: Prims(Some(Line {
                    kind: 0,
                    pose: origin,
                    thickness: 0.02,
                    scale_invariant: false,
                    points: Points(points),
                    color: PATH_COLOR,
                    colors: [],
                    indices: [],
                })),
                triangles: [],
                texts: Prims(None),
                models: [],
            })?;
        }
        Ok(())
    }
}
