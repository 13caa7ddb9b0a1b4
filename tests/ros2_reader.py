#!/usr/bin/env python3
"""Independent check of a `platoon export --ros2` directory (for CI).

    python3 tests/ros2_reader.py EXPORT_DIR MSG_DIR ORIGINAL.mcap [PART.mcap ...]
    python3 tests/ros2_reader.py RUN.mcap MSG_DIR ORIGINAL.mcap [PART.mcap ...]

EXPORT_DIR is the rosbag2 directory the export wrote (`metadata.yaml` and one MCAP file),
MSG_DIR the `platoon_msgs/msg` folder of the ROS 2 package (ros2/platoon_msgs/msg), ORIGINAL the
recording it was exported from (every part, in order, of a split one), in either profile.
Given a bare RUN.mcap instead (a `platoon run --profile ros2` recording), the checks of
`metadata.yaml` and of rosbag2's Reader are skipped and the rest is done on RUN.mcap, which is
compared with ORIGINAL: a recording of the same run in the default profile (or RUN.mcap itself).
`foxglove_msgs/msg/SceneUpdate` (`/scene`) is not in rosbags' stores: its types are read from the
definition Foxglove publishes, vendored in platoon-recording/schemas/foxglove_msgs/. Reads the export with the
PyPI package `rosbags` (not the Rust crate that wrote it) as a ROS 2 user's script would, and the
original with the PyPI `mcap` package, and checks:

- `metadata.yaml`, key by key, as ROS 2's own reader (rosbag2_storage's YAML decoder) requires
  it: `rosbag2_bagfile_information` with version 8 or 9, storage_identifier `mcap`, every key
  present with its type (duration and starting_time in nanoseconds, offered_qos_profiles a list
  at version 9 and a string at 8, type_description_hash a string, `files`, `custom_data`,
  `ros_distro`, no compression mode), the counts and times agreeing with the messages;
  `rosbags` itself is more lenient, so these checks are this script's;
- that `rosbags.rosbag2.Reader` opens it and yields, per topic, exactly the messages the metadata
  counts (rosbags pairs an MCAP channel with its metadata entry by topic, type, serialization
  format and offered QoS profiles, and silently skips the messages of a channel that pairs with
  none);
- the MCAP file with the `mcap` package: header profile `ros2`, a summary with statistics, every
  channel `cdr` with a `ros2msg` schema named as its metadata type, whose text parses;
- with `rosbags.highlevel.AnyReader`: the types are those of MSG_DIR (each `MSG_DIR/X.msg` read
  as `platoon_msgs/msg/X`) and of the ROS 2 Jazzy store (rcl_interfaces, tf2_msgs, ...), NOT
  those embedded in the file. AnyReader builds its typestore from the embedded definitions alone
  whenever the bag has any (its `default_typestore` is used only for a bag with none), so this
  script checks that every embedded definition declares the same fields as ours, and then
  replaces the reader's typestore with ours: every message of every connection is deserialized
  with our types (and must encode back to the same bytes, up to 3 bytes of final padding), and a
  non-empty type_description_hash must be the RIHS01 hash of our type;
- against the original (a part without a summary, an unfinished one, read record by record up to
  the first incomplete record): the same message count on every exported topic, at the same log
  times; the CDR topics byte for byte; `/plant/truth` (step, t, every vehicle's id, x, y, theta, v,
  omega and every error's id, e_x, e_y, e_theta), `/plant/disturbance` (step, t, every
  follower's id, delta, e_dot), `/platoon/events` (step, t, kind, vehicle with a JSON null as
  -1, json.loads(detail) equal to the original detail, {} for a null one), `/log` (stamp, level
  1-5 as 10-50, name, msg, file, line) and `/tf` (stamp, frames, translation, rotation) exactly
  (floats compared exactly); every topic of the original that the export converts is there;
- with `rosbags.dataframe.get_dataframe`: `/plant/truth` as a pandas DataFrame with one row per
  step, and a nested field (`predecessor.x`) of a sensor topic.

Prints the messages per topic and, on success, the line
`{"ok": true, "messages": N, "topics": {topic: N, ...}, ...}` and exits 0; otherwise prints each
failure and the line `{"ok": false, ...}` and exits 1.
Requires: pip install -r tests/ros2_reader.requirements.txt (`ruamel.yaml`, the YAML parser
rosbags itself reads metadata.yaml with, comes with rosbags).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import sys
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

try:
    import pandas as pd
    from mcap.reader import make_reader
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader
    from rosbags.dataframe import get_dataframe
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Nodetype
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    from rosbags.typesys.store import Typestore
    from ruamel.yaml import YAML
except ImportError as exc:  # pragma: no cover
    sys.exit(f"ros2_reader: {exc}; pip install -r tests/ros2_reader.requirements.txt")

STORE = Stores.ROS2_JAZZY
SEPARATOR = "=" * 80 + "\n"

# The topics of the export and their types (any other topic in it is a failure).
EXPORT_TYPES: list[tuple[str, str]] = [
    (r"/vehicle/\d+/sensor", "platoon_msgs/msg/SensorSample"),
    (r"/vehicle/\d+/actuation", "platoon_msgs/msg/Actuation"),
    (r"/vehicle/\d+/control", "platoon_msgs/msg/Control"),
    (r"/vehicle/\d+/v2v", "platoon_msgs/msg/Beacon"),
    (r"/vehicle/\d+/observer", "platoon_msgs/msg/ObserverTelemetry"),
    (r"/plant/truth", "platoon_msgs/msg/Truth"),
    (r"/plant/disturbance", "platoon_msgs/msg/Disturbance"),
    (r"/platoon/events", "platoon_msgs/msg/Event"),
    (r"/log", "rcl_interfaces/msg/Log"),
    (r"/tf", "tf2_msgs/msg/TFMessage"),
    (r"/scene", "foxglove_msgs/msg/SceneUpdate"),
]

# Foxglove's ROS 2 definition of SceneUpdate and the types it uses (only the foxglove_msgs ones
# are registered: geometry_msgs and builtin_interfaces are the store's).
FOXGLOVE_MSGS = (Path(__file__).resolve().parent.parent
                 / "platoon-recording/schemas/foxglove_msgs/SceneUpdate.msg")

MAX_LISTED = 20  # failures of one kind listed before "... and N more"


class Failures:
    """The failures found, by kind (each kind listed up to MAX_LISTED times)."""

    def __init__(self) -> None:
        self.items: list[str] = []
        self.kinds: Counter[str] = Counter()

    def add(self, kind: str, message: str) -> None:
        self.kinds[kind] += 1
        if self.kinds[kind] <= MAX_LISTED:
            self.items.append(f"{kind}: {message}")

    def check(self, ok: bool, kind: str, message: str) -> bool:
        if not ok:
            self.add(kind, message)
        return ok

    def __bool__(self) -> bool:
        return bool(self.kinds)

    def report(self) -> list[str]:
        lines = list(self.items)
        for kind, n in sorted(self.kinds.items()):
            if n > MAX_LISTED:
                lines.append(f"{kind}: ... and {n - MAX_LISTED} more")
        return lines


class Fatal(Exception):
    """A failure after which nothing else can be checked."""


class _NoReader:
    """In place of rosbag2's Reader for a bare MCAP file (no metadata.yaml to check)."""
    message_count = None
    connections: list[Any] = []

    def __enter__(self) -> "_NoReader":
        return self

    def __exit__(self, *_: Any) -> None:
        return None

    def messages(self) -> Iterator[tuple[Any, int, bytes]]:
        return iter(())


def export_type_of(topic: str) -> str | None:
    for pattern, msgtype in EXPORT_TYPES:
        if re.fullmatch(pattern, topic):
            return msgtype
    return None


# ---------------------------------------------------------------------------------------------
# Our types


def build_typestore(msg_dir: Path) -> tuple[Typestore, set[str]]:
    """The ROS 2 store plus every MSG_DIR/X.msg as platoon_msgs/msg/X."""
    files = sorted(msg_dir.glob("*.msg"))
    if not files:
        raise Fatal(f"no .msg file in {msg_dir}")
    ts = get_typestore(STORE)
    types: dict[str, Any] = {}
    for f in files:
        name = f"platoon_msgs/msg/{f.stem}"
        try:
            parsed = get_types_from_msg(f.read_text(encoding="utf-8"), name)
        except Exception as exc:
            raise Fatal(f"{f}: does not parse as a .msg file: {exc}") from None
        if set(parsed) != {name}:
            raise Fatal(f"{f}: declares {sorted(parsed)}, expected only {name}")
        types.update(parsed)
    try:
        foxglove = get_types_from_msg(FOXGLOVE_MSGS.read_text(encoding="utf-8"),
                                      "foxglove_msgs/msg/SceneUpdate")
    except Exception as exc:
        raise Fatal(f"{FOXGLOVE_MSGS}: does not parse: {exc}") from None
    types.update({k: v for k, v in foxglove.items() if k.startswith("foxglove_msgs/")})
    ts.register(types)
    for name in types:
        try:
            ts.generate_msgdef(name, ros_version=2)
        except Exception as exc:
            raise Fatal(f"{msg_dir}: {name} refers to a type that is not defined: {exc}") from None
    return ts, set(types)


def closure(ts: Typestore, msgtype: str) -> list[str]:
    """msgtype and every message type its fields refer to, recursively (a name `ts` does not
    define is listed, not followed)."""
    seen: list[str] = []
    todo = [msgtype]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.append(name)
        if name not in ts.fielddefs:
            continue
        _, fields = ts.fielddefs[name]
        for _, desc in fields:
            node: Any = desc
            if node[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                node = node[1][0]  # (element type, length)
            if node[0] == Nodetype.NAME:
                todo.append(str(node[1]))
    return seen


def normalized_constants(consts: Sequence[tuple[str, str, Any]]) -> list[tuple[str, str, Any]]:
    # `byte` (ROS 2's octet) and `uint8` hold the same values; ROS 2's Log.msg says byte.
    return [(n, "uint8" if t in ("byte", "char") else t, v) for n, t, v in consts]


# ---------------------------------------------------------------------------------------------
# metadata.yaml as ROS 2 reads it


def is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def check_metadata_yaml(export_dir: Path, f: Failures) -> dict[str, Any]:
    path = export_dir / "metadata.yaml"
    if not path.is_file():
        raise Fatal(f"{path} does not exist")
    try:
        doc = YAML(typ="safe").load(path.read_text(encoding="utf-8"))
    except Exception as exc:
        raise Fatal(f"{path}: not YAML: {exc}") from None
    if not isinstance(doc, dict) or not isinstance(
        info := doc.get("rosbag2_bagfile_information"), dict
    ):
        raise Fatal(f"{path}: no mapping `rosbag2_bagfile_information`")
    k = "metadata.yaml"
    version = info.get("version")
    if not (is_int(version) and version in (8, 9)):
        raise Fatal(f"{path}: version {version!r}, expected 8 or 9 (rosbags reads up to 9)")
    expected_keys = {
        "version", "storage_identifier", "duration", "starting_time", "message_count",
        "topics_with_message_count", "compression_format", "compression_mode",
        "relative_file_paths", "files", "custom_data", "ros_distro",
    }
    f.check(not (missing := expected_keys - set(info)), k, f"keys missing: {sorted(missing)}")
    f.check(not (extra := set(info) - expected_keys), k, f"unknown keys: {sorted(extra)}")
    f.check(info.get("storage_identifier") == "mcap", k,
            f"storage_identifier {info.get('storage_identifier')!r}, expected 'mcap'")

    def ns(node: Any, key: str, where: str) -> int | None:
        if not (isinstance(node, dict) and set(node) == {key} and is_int(node[key])
                and node[key] >= 0):
            f.add(k, f"{where}: {node!r}, expected {{{key}: <unsigned integer>}}")
            return None
        return int(node[key])

    ns(info.get("duration"), "nanoseconds", "duration")
    ns(info.get("starting_time"), "nanoseconds_since_epoch", "starting_time")
    f.check(is_int(info.get("message_count")), k, "message_count is not an integer")
    f.check(info.get("compression_format") == "", k,
            f"compression_format {info.get('compression_format')!r}, expected '' (the MCAP "
            "chunks carry their own compression)")
    f.check(info.get("compression_mode") == "", k,
            f"compression_mode {info.get('compression_mode')!r}, expected ''")
    rel = info.get("relative_file_paths")
    if isinstance(rel, list) and len(rel) == 1 and isinstance(rel[0], str):
        name = rel[0]
        f.check("/" not in name and "\\" not in name and name.endswith(".mcap"), k,
                f"relative_file_paths[0] {name!r}: expected a bare *.mcap file name")
        f.check((export_dir / name).is_file(), k, f"{name} is not in {export_dir}")
        files = info.get("files")
        if not (isinstance(files, list) and len(files) == 1 and isinstance(files[0], dict)):
            f.add(k, f"files {files!r}, expected one entry")
        else:
            entry = files[0]
            f.check(set(entry) == {"path", "starting_time", "duration", "message_count"}, k,
                    f"files[0] keys {sorted(entry)}")
            f.check(entry.get("path") == name, k,
                    f"files[0].path {entry.get('path')!r} != {name!r}")
            f.check(entry.get("starting_time") == info.get("starting_time"), k,
                    "files[0].starting_time != starting_time")
            f.check(entry.get("duration") == info.get("duration"), k,
                    "files[0].duration != duration")
            f.check(entry.get("message_count") == info.get("message_count"), k,
                    "files[0].message_count != message_count")
    else:
        f.add(k, f"relative_file_paths {rel!r}, expected one file name")
    custom = info.get("custom_data")
    f.check(custom is None or (isinstance(custom, dict) and all(
        isinstance(a, str) and isinstance(b, str) for a, b in custom.items())), k,
        f"custom_data {custom!r}: expected null or a mapping of strings to strings")
    f.check(isinstance(info.get("ros_distro"), str), k, "ros_distro is not a string")

    topics = info.get("topics_with_message_count")
    if not isinstance(topics, list):
        raise Fatal(f"{path}: topics_with_message_count is not a list")
    names: list[str] = []
    for i, t in enumerate(topics):
        where = f"topics_with_message_count[{i}]"
        if not (isinstance(t, dict) and set(t) == {"topic_metadata", "message_count"}
                and isinstance(md := t["topic_metadata"], dict)):
            f.add(k, f"{where}: expected exactly topic_metadata and message_count")
            continue
        f.check(is_int(t["message_count"]), k, f"{where}.message_count is not an integer")
        want = {"name", "type", "serialization_format", "offered_qos_profiles",
                "type_description_hash"}
        f.check(set(md) == want, k, f"{where}.topic_metadata keys {sorted(md)}, expected "
                f"{sorted(want)}")
        topic = md.get("name")
        f.check(isinstance(topic, str) and topic.startswith("/"), k, f"{where}.name {topic!r}")
        names.append(str(topic))
        f.check(isinstance(md.get("type"), str) and "/msg/" in md.get("type", ""), k,
                f"{where} ({topic}): type {md.get('type')!r}, expected pkg/msg/Type")
        f.check(md.get("serialization_format") == "cdr", k,
                f"{where} ({topic}): serialization_format {md.get('serialization_format')!r}")
        qos = md.get("offered_qos_profiles")
        if version >= 9:
            f.check(isinstance(qos, list), k, f"{where} ({topic}): offered_qos_profiles {qos!r}: a "
                    "list at version 9")
        else:
            f.check(isinstance(qos, str), k, f"{where} ({topic}): offered_qos_profiles {qos!r}: a "
                    "string at version 8")
        f.check(isinstance(md.get("type_description_hash"), str), k,
                f"{where} ({topic}): type_description_hash is not a string")
    dup = [n for n, c in Counter(names).items() if c > 1]
    f.check(not dup, k, f"topics listed twice: {dup}")
    if all(is_int(t.get("message_count")) for t in topics if isinstance(t, dict)):
        total = sum(t["message_count"] for t in topics if isinstance(t, dict))
        f.check(total == info.get("message_count"), k,
                f"message_count {info.get('message_count')} != the topics' sum {total}")
    return info


# ---------------------------------------------------------------------------------------------
# The MCAP file with the mcap package


def check_mcap_file(mcap_path: Path, info: dict[str, Any], f: Failures) -> None:
    k = "mcap"
    types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"]
             for t in info["topics_with_message_count"]}
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    with mcap_path.open("rb") as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        f.check(header.profile == "ros2", k, f"header profile {header.profile!r}, expected 'ros2'")
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            f.add(k, "no summary with a statistics record (ROS 2's MCAP plugin needs it)")
            return
        topics_seen: Counter[str] = Counter()
        for ch in summary.channels.values():
            topics_seen[ch.topic] += 1
            f.check(ch.message_encoding == "cdr", k,
                    f"{ch.topic}: message encoding {ch.message_encoding!r}")
            schema = summary.schemas.get(ch.schema_id)
            if not f.check(schema is not None, k, f"{ch.topic}: no schema"):
                continue
            assert schema is not None
            f.check(schema.encoding == "ros2msg", k,
                    f"{ch.topic}: schema encoding {schema.encoding!r}")
            f.check(schema.name == types.get(ch.topic), k,
                    f"{ch.topic}: schema name {schema.name!r}, metadata type "
                    f"{types.get(ch.topic)!r}")
            text = schema.data.decode("utf-8", "replace")
            f.check(bool(text.strip()), k, f"{ch.topic}: empty schema text")
            try:
                alone = get_typestore(Stores.EMPTY)
                alone.register(get_types_from_msg(text, schema.name))
                missing = [n for n in closure(alone, schema.name) if n not in alone.fielddefs]
                f.check(not missing, k, f"{ch.topic}: the schema text of {schema.name} lacks "
                        f"the nested types {missing}")
            except Exception as exc:
                f.add(k, f"{ch.topic}: schema text of {schema.name} does not parse: {exc}")
            n = summary.statistics.channel_message_counts.get(ch.id, 0)
            f.check(n == counts.get(ch.topic), k,
                    f"{ch.topic}: {n} messages in the MCAP statistics, "
                    f"{counts.get(ch.topic)} in metadata.yaml")
        f.check(set(topics_seen) == set(types), k,
                f"channels {sorted(topics_seen)} != metadata topics {sorted(types)}")
        f.check(all(c == 1 for c in topics_seen.values()), k,
                f"a topic with several channels: {[t for t, c in topics_seen.items() if c > 1]}")
        total = summary.statistics.message_count
        f.check(total == info["message_count"], k,
                f"statistics message_count {total} != metadata.yaml's {info['message_count']}")
        for chunk in summary.chunk_indexes:
            f.check(bool(chunk.message_index_offsets) or chunk.message_end_time == 0, k,
                    f"chunk at {chunk.chunk_start_offset} has no message indexes (rosbags "
                    "skips such a chunk's messages)")


# ---------------------------------------------------------------------------------------------
# Conversion of messages to comparable values


def f64(x: Any) -> float:
    return float(x)


def truth_export(m: Any) -> dict[str, Any]:
    return {
        "step": int(m.step), "t": f64(m.t),
        "vehicles": [{"id": int(v.id), "x": f64(v.x), "y": f64(v.y), "theta": f64(v.theta),
                      "v": f64(v.v), "omega": f64(v.omega)} for v in m.vehicles],
        "errors": [{"id": int(e.id), "e_x": f64(e.e_x), "e_y": f64(e.e_y),
                    "e_theta": f64(e.e_theta)} for e in m.errors],
    }


def truth_original(j: dict[str, Any]) -> dict[str, Any]:
    return {
        "step": int(j["step"]), "t": f64(j["t"]),
        "vehicles": [{"id": int(v["id"]), **{a: f64(v[a]) for a in
                      ("x", "y", "theta", "v", "omega")}} for v in j["vehicles"]],
        "errors": [{"id": int(e["id"]), **{a: f64(e[a]) for a in ("e_x", "e_y", "e_theta")}}
                   for e in j["errors"]],
    }


def disturbance_export(m: Any) -> dict[str, Any]:
    return {
        "step": int(m.step), "t": f64(m.t),
        "followers": [{"id": int(x.id), "delta": [f64(a) for a in x.delta],
                       "e_dot": [f64(a) for a in x.e_dot]} for x in m.followers],
    }


def disturbance_original(j: dict[str, Any]) -> dict[str, Any]:
    return {
        "step": int(j["step"]), "t": f64(j["t"]),
        "followers": [{"id": int(x["id"]), "delta": [f64(a) for a in x["delta"]],
                       "e_dot": [f64(a) for a in x["e_dot"]]} for x in j["followers"]],
    }


def event_export(m: Any) -> dict[str, Any]:
    try:
        detail = json.loads(m.detail)
    except ValueError as exc:
        raise ValueError(f"detail is not JSON: {exc}: {m.detail!r}") from None
    return {"step": int(m.step), "t": f64(m.t), "vehicle": int(m.vehicle), "kind": m.kind,
            "detail": detail}


def event_original(j: dict[str, Any]) -> dict[str, Any]:
    vehicle = j.get("vehicle")
    detail = j.get("detail")
    return {"step": int(j["step"]), "t": f64(j["t"]),
            "vehicle": -1 if vehicle is None else int(vehicle), "kind": j["kind"],
            "detail": {} if detail is None else detail}


def log_export(m: Any) -> dict[str, Any]:
    return {"stamp": [int(m.stamp.sec), int(m.stamp.nanosec)], "level": int(m.level),
            "name": m.name, "msg": m.msg, "file": m.file, "line": int(m.line)}


def log_original(j: dict[str, Any]) -> dict[str, Any]:
    # foxglove.Log levels 1-5 (DEBUG, INFO, WARNING, ERROR, FATAL) are rcl's 10-50
    return {"stamp": [int(j["timestamp"]["sec"]), int(j["timestamp"]["nsec"])],
            "level": min(int(j["level"]), 5) * 10, "name": j.get("name", ""),
            "msg": j["message"], "file": j.get("file", ""), "line": int(j.get("line", 0))}


def tf_export(m: Any) -> list[dict[str, Any]]:
    return [{"stamp": [int(x.header.stamp.sec), int(x.header.stamp.nanosec)],
             "parent": x.header.frame_id, "child": x.child_frame_id,
             "translation": [f64(x.transform.translation.x), f64(x.transform.translation.y),
                             f64(x.transform.translation.z)],
             "rotation": [f64(x.transform.rotation.x), f64(x.transform.rotation.y),
                          f64(x.transform.rotation.z), f64(x.transform.rotation.w)]}
            for x in m.transforms]


def tf_original(j: dict[str, Any]) -> list[dict[str, Any]]:
    t, r = j["translation"], j["rotation"]
    return [{"stamp": [int(j["timestamp"]["sec"]), int(j["timestamp"]["nsec"])],
             "parent": j["parent_frame_id"], "child": j["child_frame_id"],
             "translation": [f64(t["x"]), f64(t["y"]), f64(t["z"])],
             "rotation": [f64(r["x"]), f64(r["y"]), f64(r["z"]), f64(r["w"])]}]


def scene_export(m: Any) -> dict[str, Any]:
    def pose(p: Any) -> list[float]:
        return [f64(p.position.x), f64(p.position.y), f64(p.position.z), f64(p.orientation.x),
                f64(p.orientation.y), f64(p.orientation.z), f64(p.orientation.w)]

    def color(c: Any) -> list[float]:
        return [f64(c.r), f64(c.g), f64(c.b), f64(c.a)]

    def vec(v: Any) -> list[float]:
        return [f64(v.x), f64(v.y), f64(v.z)]

    return {"deletions": len(m.deletions), "entities": [{
        "timestamp": [int(e.timestamp.sec), int(e.timestamp.nanosec)],
        "frame_id": e.frame_id, "id": e.id,
        "lifetime": [int(e.lifetime.sec), int(e.lifetime.nanosec)],
        "frame_locked": bool(e.frame_locked),
        "metadata": [[kv.key, kv.value] for kv in e.metadata],
        "others": [len(e.arrows), len(e.spheres), len(e.cylinders), len(e.triangles),
                   len(e.models)],
        "cubes": [[pose(c.pose), vec(c.size), color(c.color)] for c in e.cubes],
        "lines": [[int(x.type), pose(x.pose), f64(x.thickness), bool(x.scale_invariant),
                   [vec(p) for p in x.points], color(x.color), len(x.colors), len(x.indices)]
                  for x in e.lines],
        "texts": [[pose(t.pose), bool(t.billboard), f64(t.font_size), bool(t.scale_invariant),
                   color(t.color), t.text] for t in e.texts],
    } for e in m.entities]}


def scene_original(j: dict[str, Any]) -> dict[str, Any]:
    def pose(p: dict[str, Any]) -> list[float]:
        a, b = p["position"], p["orientation"]
        return [f64(a["x"]), f64(a["y"]), f64(a["z"]), f64(b["x"]), f64(b["y"]), f64(b["z"]),
                f64(b["w"])]

    def color(c: dict[str, Any]) -> list[float]:
        return [f64(c["r"]), f64(c["g"]), f64(c["b"]), f64(c["a"])]

    def vec(v: dict[str, Any]) -> list[float]:
        return [f64(v["x"]), f64(v["y"]), f64(v["z"])]

    return {"deletions": len(j["deletions"]), "entities": [{
        "timestamp": [int(e["timestamp"]["sec"]), int(e["timestamp"]["nsec"])],
        "frame_id": e["frame_id"], "id": e["id"],
        "lifetime": [int(e["lifetime"]["sec"]), int(e["lifetime"]["nsec"])],
        "frame_locked": bool(e["frame_locked"]),
        "metadata": [[kv["key"], kv["value"]] for kv in e["metadata"]],
        "others": [len(e[k]) for k in ("arrows", "spheres", "cylinders", "triangles", "models")],
        "cubes": [[pose(c["pose"]), vec(c["size"]), color(c["color"])] for c in e["cubes"]],
        "lines": [[int(x["type"]), pose(x["pose"]), f64(x["thickness"]),
                   bool(x["scale_invariant"]), [vec(p) for p in x["points"]], color(x["color"]),
                   len(x["colors"]), len(x["indices"])] for x in e["lines"]],
        "texts": [[pose(t["pose"]), bool(t["billboard"]), f64(t["font_size"]),
                   bool(t["scale_invariant"]), color(t["color"]), t["text"]] for t in e["texts"]],
    } for e in j["entities"]]}


# topic -> (from the exported message, from the original JSON)
CONVERTED: dict[str, tuple[Callable[[Any], Any], Callable[[Any], Any]]] = {
    "/plant/truth": (truth_export, truth_original),
    "/plant/disturbance": (disturbance_export, disturbance_original),
    "/platoon/events": (event_export, event_original),
    "/log": (log_export, log_original),
    "/tf": (tf_export, tf_original),
    "/scene": (scene_export, scene_original),
}


def canonical(value: Any) -> str:
    """Exact and order-free text of a value: floats by repr (so -0.0 != 0.0, NaN == NaN)."""
    return json.dumps(value, sort_keys=True, allow_nan=True)


def first_difference(exported: Any, original: Any, path: str = "") -> str:
    """Where two values first differ, for a failure message."""
    if isinstance(exported, dict) and isinstance(original, dict):
        for key in sorted(set(exported) | set(original)):
            if key not in exported or key not in original:
                return f"{path}.{key}: only in the {'export' if key in exported else 'original'}"
            if canonical(exported[key]) != canonical(original[key]):
                return first_difference(exported[key], original[key], f"{path}.{key}")
    elif isinstance(exported, list) and isinstance(original, list):
        if len(exported) != len(original):
            return f"{path}: {len(exported)} items exported, {len(original)} in the original"
        for i, (a, b) in enumerate(zip(exported, original)):
            if canonical(a) != canonical(b):
                return first_difference(a, b, f"{path}[{i}]")
    return f"{path or 'the message'}: exported {exported!r}, original {original!r}"


def digest(data: bytes | memoryview) -> str:
    return hashlib.sha1(bytes(data)).hexdigest()


# ---------------------------------------------------------------------------------------------
# The original recording


def read_original(paths: list[Path], topics: dict[str, str]) -> Iterator[tuple[str, int, bytes]]:
    """(topic, log time, data) of every message of every part, in file order; fills `topics`
    (topic -> message encoding) with every channel, those without messages too. A part without
    a summary (an unfinished file) is read record by record up to the first incomplete one."""
    for path in paths:
        with path.open("rb") as stream:
            try:
                summary = make_reader(stream).get_summary()
            except Exception:
                summary = None
            stream.seek(0)
            if summary is not None:
                for channel in summary.channels.values():
                    topics.setdefault(channel.topic, channel.message_encoding)
                for _, channel, message in make_reader(stream).iter_messages(
                    log_time_order=False
                ):
                    yield channel.topic, message.log_time, message.data
                continue
            channels: dict[int, Channel] = {}
            records = StreamReader(stream, skip_magic=False, validate_crcs=False).records
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    break
                except Exception as exc:
                    print(f"note: {path}: unfinished, read up to an incomplete record ({exc!r})",
                          file=sys.stderr)
                    break
                if isinstance(record, Channel):
                    channels[record.id] = record
                    topics.setdefault(record.topic, record.message_encoding)
                elif isinstance(record, Message) and record.channel_id in channels:
                    yield channels[record.channel_id].topic, record.log_time, record.data


# ---------------------------------------------------------------------------------------------


def info_of_mcap(path: Path) -> dict[str, Any]:
    """What metadata.yaml would say of a bare MCAP file, from its summary."""
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    if summary is None or summary.statistics is None:
        raise Fatal(f"{path}: no summary with statistics")
    stats = summary.statistics
    topics = [{"topic_metadata": {"name": ch.topic, "type": summary.schemas[ch.schema_id].name,
                                  "serialization_format": ch.message_encoding,
                                  "offered_qos_profiles": "", "type_description_hash": ""},
               "message_count": stats.channel_message_counts.get(ch.id, 0)}
              for ch in summary.channels.values() if ch.schema_id in summary.schemas]
    return {"version": 0, "message_count": stats.message_count,
            "starting_time": {"nanoseconds_since_epoch": stats.message_start_time},
            "duration": {"nanoseconds": stats.message_end_time - stats.message_start_time},
            "topics_with_message_count": topics, "relative_file_paths": [path.name]}


def run(export_dir: Path, msg_dir: Path, originals: list[Path]) -> dict[str, Any]:
    f = Failures()
    ts, _ = build_typestore(msg_dir)
    bare = export_dir.is_file()  # a ros2-profile recording, not a rosbag2 directory
    info = info_of_mcap(export_dir) if bare else check_metadata_yaml(export_dir, f)
    md_topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]
                 if isinstance(t, dict) and isinstance(t.get("topic_metadata"), dict)}

    # the topics and their types
    for topic, t in md_topics.items():
        msgtype = t["topic_metadata"].get("type")
        want = export_type_of(topic)
        if f.check(want is not None, "topics", f"{topic}: not a topic the export writes"):
            f.check(msgtype == want, "topics", f"{topic}: type {msgtype!r}, expected {want!r}")
        if not f.check(msgtype in ts.fielddefs, "types",
                       f"{topic}: type {msgtype!r} is in neither {msg_dir} nor the {STORE.name} "
                       "store"):
            continue
        rihs = t["topic_metadata"].get("type_description_hash")
        if rihs:
            f.check(rihs == ts.hash_rihs01(msgtype), "types",
                    f"{topic}: type_description_hash {rihs} != {ts.hash_rihs01(msgtype)} (the "
                    f"RIHS01 hash of our {msgtype}; write it or leave it '')")
    if f:  # what follows needs a sound metadata.yaml and known types
        return {"ok": False, "messages": 0, "topics": {}, "failures": f.report()}

    # 1. rosbags' rosbag2 Reader: it opens, and yields what the metadata counts
    counts_md: dict[str, int] = {n: int(t["message_count"]) for n, t in md_topics.items()}
    counts_rd: Counter[str] = Counter(counts_md if bare else {})
    first = last = None
    try:
        with Reader(export_dir) if not bare else _NoReader() as reader:
            if not bare:
                f.check(reader.message_count == info["message_count"], "rosbag2.Reader",
                        f"message_count {reader.message_count} != {info['message_count']}")
                f.check(sorted(c.topic for c in reader.connections) == sorted(md_topics),
                        "rosbag2.Reader", "its connections are not metadata.yaml's topics")
            for conn, timestamp, _ in reader.messages():
                counts_rd[conn.topic] += 1
                first = timestamp if first is None else min(first, timestamp)
                last = timestamp if last is None else max(last, timestamp)
    except Exception as exc:
        raise Fatal(f"rosbags.rosbag2.Reader({export_dir}): {type(exc).__name__}: {exc}") from None
    for topic, n in counts_md.items():
        hint = (" (rosbags pairs a channel with its metadata entry by topic, type = schema name, "
                "serialization format and the parsed offered_qos_profiles of both: they must "
                "agree)") if counts_rd[topic] < n else ""
        f.check(counts_rd[topic] == n, "rosbag2.Reader",
                f"{topic}: metadata.yaml counts {n} messages, rosbags read {counts_rd[topic]}"
                f"{hint}")
    if first is not None and last is not None:
        start = info["starting_time"]["nanoseconds_since_epoch"]
        duration = info["duration"]["nanoseconds"]
        f.check(start == first, "metadata.yaml",
                f"starting_time {start} != the first log time {first}")
        f.check(duration == last - first, "metadata.yaml",
                f"duration {duration} != last - first log time {last - first}")

    # 2. the MCAP file itself
    check_mcap_file(export_dir if bare else export_dir / info["relative_file_paths"][0], info, f)

    # 3. AnyReader with our types; every message deserialized
    exported: dict[str, dict[int, list[str]]] = defaultdict(lambda: defaultdict(list))
    counts: Counter[str] = Counter()
    deser_failures = 0
    df_steps: list[int] | None = None
    try:
        areader = AnyReader([export_dir], default_typestore=ts)
        areader.open()
    except Exception as exc:
        raise Fatal(f"rosbags.highlevel.AnyReader([{export_dir}]): {type(exc).__name__}: "
                    f"{exc}") from None
    try:
        embedded = areader.typestore  # built from the file's own definitions
        checked: set[str] = set()
        for conn in areader.connections:
            if conn.msgtype not in embedded.fielddefs:
                f.add("schema", f"{conn.topic}: {conn.msgtype} has no embedded definition")
                continue
            for name in closure(embedded, conn.msgtype):
                if name in checked:
                    continue
                checked.add(name)
                if not f.check(name in embedded.fielddefs, "schema",
                               f"{conn.topic}: the embedded definition of {conn.msgtype} lacks "
                               f"its nested type {name}"):
                    continue
                if not f.check(name in ts.fielddefs, "schema",
                               f"the embedded type {name} is not one of ours"):
                    continue
                (ec, ef), (oc, of) = embedded.fielddefs[name], ts.fielddefs[name]
                f.check(ef == of, "schema", f"the embedded {name} declares the fields {ef}, "
                        f"ours (MSG_DIR or the store) {of}")
                f.check(normalized_constants(ec) == normalized_constants(oc), "schema",
                        f"the embedded {name} declares the constants {ec}, ours {oc}")
        # deserialize with ours, not with the embedded definitions
        areader.typestore = ts
        for conn, timestamp, raw in areader.messages():
            topic = conn.topic
            counts[topic] += 1
            try:
                msg = ts.deserialize_cdr(raw, conn.msgtype)
                again = ts.serialize_cdr(msg, conn.msgtype)
                tail = bytes(raw[len(again):])
                if bytes(raw[: len(again)]) != again or len(tail) > 3 or tail.strip(b"\0"):
                    raise ValueError("does not encode back to the same bytes")
                if topic in CONVERTED:
                    value = CONVERTED[topic][0](msg)
                else:
                    value = digest(raw)
                exported[topic][timestamp].append(canonical(value))
            except Exception as exc:
                deser_failures += 1
                f.add("deserialize", f"{topic} ({conn.msgtype}) message {counts[topic]}, log "
                      f"time {timestamp}: {type(exc).__name__}: {exc}")

        # 4. the DataFrames
        try:
            if "/plant/truth" in md_topics:
                df = get_dataframe(areader, "/plant/truth", ["step", "t", "vehicles", "errors"])
                f.check(isinstance(df, pd.DataFrame) and len(df) == counts["/plant/truth"],
                        "dataframe", f"/plant/truth: {len(df)} rows, "
                        f"{counts['/plant/truth']} messages")
                df_steps = [int(s) for s in df["step"]]
                f.check(len(set(df_steps)) == len(df_steps), "dataframe",
                        f"/plant/truth: steps repeated: "
                        f"{sorted(x for x, c in Counter(df_steps).items() if c > 1)[:10]}")
                f.check(df.index.is_monotonic_increasing, "dataframe",
                        "/plant/truth: the index (log times) decreases")
            sensors = sorted(t for t in md_topics if re.fullmatch(r"/vehicle/\d+/sensor", t))
            if sensors:
                df = get_dataframe(areader, sensors[0], ["step", "vehicle", "predecessor.x", "v"])
                f.check(len(df) == counts[sensors[0]], "dataframe",
                        f"{sensors[0]}: {len(df)} rows, {counts[sensors[0]]} messages")
        except Exception as exc:
            f.add("dataframe", f"{type(exc).__name__}: {exc}")
    finally:
        areader.close()
    f.check(deser_failures == 0, "deserialize", f"{deser_failures} messages failed")

    # 5. the original
    original: dict[str, dict[int, list[str]]] = defaultdict(lambda: defaultdict(list))
    counts_orig: Counter[str] = Counter()
    channel_topics: dict[str, str] = {}
    orig_steps: list[int] = []
    for topic, log_time, data in read_original(originals, channel_topics):
        encoding = channel_topics[topic]
        counts_orig[topic] += 1
        if topic not in md_topics:
            continue
        try:
            if topic in CONVERTED and encoding == "json":
                value = CONVERTED[topic][1](json.loads(data))
            elif topic in CONVERTED:  # a ros2-profile original: CDR with our types
                msgtype = md_topics[topic]["topic_metadata"]["type"]
                value = CONVERTED[topic][0](ts.deserialize_cdr(data, msgtype))
            else:
                value = digest(data)
            if topic == "/plant/truth":
                orig_steps.append(value["step"])
        except Exception as exc:
            f.add("original", f"{topic} at log time {log_time}: {type(exc).__name__}: {exc}")
            continue
        original[topic][log_time].append(canonical(value))
    if df_steps is not None:  # one row per step of the original
        f.check(sorted(df_steps) == sorted(orig_steps), "dataframe",
                f"/plant/truth: the DataFrame's {len(df_steps)} rows are not the original's "
                f"{len(orig_steps)} steps (first differing: "
                f"{sorted(set(df_steps) ^ set(orig_steps))[:5]})")
    left_out: dict[str, int] = {}
    for topic in channel_topics:
        if topic in md_topics:
            continue
        left_out[topic] = counts_orig[topic]
        f.check(export_type_of(topic) is None, "compare",
                f"{topic} ({counts_orig[topic]} messages) is in the original, not in the "
                "export")
    for topic in md_topics:
        if not f.check(topic in channel_topics, "compare", f"{topic} is not in the original"):
            continue
        f.check(counts[topic] == counts_orig[topic], "compare",
                f"{topic}: {counts[topic]} messages exported, {counts_orig[topic]} in the "
                "original")
        ex, orig = exported[topic], original[topic]
        if set(ex) != set(orig):
            only_ex = sorted(set(ex) - set(orig))
            only_or = sorted(set(orig) - set(ex))
            f.add("compare", f"{topic}: log times only in the export {only_ex[:5]}"
                  f"{' ...' if len(only_ex) > 5 else ''}, only in the original {only_or[:5]}"
                  f"{' ...' if len(only_or) > 5 else ''}")
        for log_time in sorted(set(ex) & set(orig)):
            a, b = Counter(ex[log_time]), Counter(orig[log_time])
            if a != b:
                only_a, only_b = sorted((a - b).elements()), sorted((b - a).elements())
                if len(only_a) == len(only_b) == 1 and topic in CONVERTED:
                    what = first_difference(json.loads(only_a[0]), json.loads(only_b[0]))
                else:
                    what = (f"{len(only_a)} exported message(s) {only_a[:2]} without their "
                            f"like in the original, {len(only_b)} original {only_b[:2]}")
                f.add("compare", f"{topic} at log time {log_time}: {what}")

    # the counts, also on failure
    width = max((len(t) for t in counts_md), default=10)
    for topic in sorted(counts_md):
        t = md_topics[topic]["topic_metadata"]
        print(f"{topic:<{width}}  {t['type']:<36} {counts[topic]:>8} messages")
    for topic, n in sorted(left_out.items()):
        print(f"{topic:<{width}}  {'(left out)':<36} {n:>8} messages")

    result: dict[str, Any] = {
        "ok": not f,
        "messages": sum(counts.values()),
        "topics": dict(sorted(counts.items())),
        "version": info["version"],
        "left_out": left_out,
    }
    if f:
        result["failures"] = f.report()
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("export_dir", type=Path, help="the rosbag2 directory")
    parser.add_argument("msg_dir", type=Path, help="ros2/platoon_msgs/msg")
    parser.add_argument("original", type=Path, nargs="+", help="the recording (every part)")
    args = parser.parse_args()
    try:
        result = run(args.export_dir, args.msg_dir, args.original)
    except Fatal as exc:
        print(f"ros2_reader: FAILED: {exc}", file=sys.stderr)
        print(json.dumps({"ok": False, "failures": [str(exc)]}))
        return 1
    if not result["ok"]:
        for line in result["failures"]:
            print(f"ros2_reader: FAILED: {line}", file=sys.stderr)
        print(json.dumps(result))
        return 1
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
