#!/usr/bin/env python3
"""Independent check of a platoon MCAP recording (for CI).

    python3 tests/validate_mcap.py FILE.mcap [--expect-steps N] [--expect-vehicles V]
                                             [--expect-followers n] [--partial] [-v]

Reads FILE with the PyPI `mcap` package (not the Rust crate that wrote it) and decodes and
validates every message, from the schema embedded in the file alone:
- message encoding `json`, schema encoding `jsonschema`: parsed as JSON and validated with
  `jsonschema-rs` (the schema's own `$schema` draft, 2020-12 when it names none), compiled once
  per schema; the schema itself is checked by `jsonschema`, which validates the first message of
  each channel too (the two must agree) and explains a failure;
- message encoding `cdr`, schema encoding `ros2msg` (the per-vehicle streams): decoded by a codec
  compiled from the schema text (tests/cdr_layout.py: `struct` layouts), which also checks that
  the fields encode back to the same bytes (zero padding, bools 0/1, NUL-terminated UTF-8
  strings, nothing left over); the first message of each channel is decoded by
  `mcap-ros2-support` from the same text as well, and the two must agree.
Any other pair is a failure. Also checks that sequences count 1, 2, ... per channel, that
log_time == publish_time and never decreases on a channel, that the metadata record `scenario`
and the attachment `scenario.toml` exist, and that the summary's message count matches what was
read.

Counts: without --expect-steps, N is the number of /plant/truth messages (a run that ended early
ends after a whole step), and every /vehicle/<i>/sensor and /actuation has each step 0..N-1
exactly once, every agent stream each step at most once.
--expect-steps N: exactly N messages on /plant/truth, with steps 0..N-1 in order, and on every
  /vehicle/<i>/sensor and /actuation (i = 0..V-1), each step 0..N-1 exactly once; the same on
  /vehicle/<i>/control, /v2v and /vehicle/<i>/observer (i = 1..V-1) for a lockstep or fused run
  without faults (metadata `resolved_toml`); with faults, or in real time, at most once per step
  (what a faulted agent did not publish is missing), and for a vehicle of an agent program
  (`[[agents]]`); no /vehicle/<i>/... topic outside those.
--expect-vehicles V: V vehicles in all, the leader included (ids 0..V-1, followers 1..V-1);
  --expect-followers n is the same as --expect-vehicles n+1. Without either, V is taken from the
  metadata key `followers` (+1). Given, it must agree with that key, and every /plant/truth
  message must list vehicles 0..V-1 and errors 1..V-1.
--partial: FILE was not finished (a killed writer): read linearly up to the first incomplete
  record instead of through the summary; the summary checks are skipped.
A part of a split recording (metadata record `split`) is checked from its `first_step`, as if
its steps were counted from 0 there.
A file of header profile `ros2` (`platoon run --profile ros2`) must have every channel `cdr`
(an event's detail is then JSON text, parsed for the checks above).
A recording that thins topics (`platoon run --exclude/--topics/--every`: its metadata record
`recording`, key `thinned`, topic -> N) holds no message of a topic with N = 0 and at most one
in N steps of the others; a thinned /plant/truth holds steps 0, N, 2N, ... in order.

Prints "N messages, M topics, all valid (K validated)" (K = N: every message was decoded and
validated) and exits 0, or prints what failed and exits 1.
Requires: pip install -r tests/validate_mcap.requirements.txt.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tomllib
from collections import defaultdict
from typing import Any, Callable

try:
    import jsonschema
    import jsonschema_rs
    from jsonschema.validators import validator_for
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap.records import Attachment, Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader
    from mcap_ros2._dynamic import generate_dynamic

    from cdr_layout import CdrError, Codec
except ImportError as e:  # pragma: no cover
    print(f"validate_mcap: {e}; install with `pip install -r tests/validate_mcap.requirements.txt`",
          file=sys.stderr)
    sys.exit(2)

VEHICLE_TOPIC = re.compile(r"^/vehicle/(\d+)/(sensor|actuation|control|v2v|observer)$")
PLANT_STREAMS = ("sensor", "actuation")  # the plant's: one per step, always
AGENT_STREAMS = ("control", "v2v")  # the agents': one per step the agent computed
MAX_REPORTS = 20  # failures printed per kind


class Checker:
    # Failures of these kinds explain the others: print them first.
    FIRST = ("file", "args", "metadata", "schema", "channel")

    def __init__(self) -> None:
        self.failures: list[tuple[str, str]] = []  # (kind, message)
        self.kind_counts: defaultdict[str, int] = defaultdict(int)

    def fail(self, kind: str, message: str) -> None:
        self.kind_counts[kind] += 1
        n = self.kind_counts[kind]
        if n <= MAX_REPORTS:
            self.failures.append((kind, message))
        elif n == MAX_REPORTS + 1:
            self.failures.append((kind, f"... more failures of kind '{kind}' not shown"))

    def sorted_failures(self) -> list[str]:
        first = [m for k, m in self.failures if k in self.FIRST]
        return first + [m for k, m in self.failures if k not in self.FIRST]


ENCODINGS = {"jsonschema": "json", "ros2msg": "cdr"}  # schema encoding -> message encoding


class Ros2Codec:
    """The codec of one `ros2msg` schema, compiled from the schema text alone
    (tests/cdr_layout.py), and the decoder `mcap-ros2-support` builds from the same text: the
    first message of each channel goes through both, which must agree."""

    def __init__(self, name: str, text: str) -> None:
        self.codec = Codec(name, text)
        self.reference = generate_dynamic(name, text)[name]


def as_fields(value: Any) -> Any:
    """A message decoded by `mcap-ros2-support` as dicts and lists."""
    if hasattr(value, "__slots__"):
        return {slot: as_fields(getattr(value, slot)) for slot in value.__slots__}
    if isinstance(value, (list, tuple)):
        return [as_fields(v) for v in value]
    return value


class JsonValidator:
    """The validators of one JSON Schema: `jsonschema-rs`, compiled once, for every message, and
    `jsonschema` (Python), which checked the schema itself, for the first message of each
    channel (the two must agree) and to explain a failure."""

    def __init__(self, doc: Any, reference: Any) -> None:
        self.reference = reference
        if "$schema" in doc:
            self.fast = jsonschema_rs.validator_for(doc)
        else:
            self.fast = jsonschema_rs.Draft202012Validator(doc)

    def error(self, value: Any, first: bool) -> str | None:
        """Why `value` is invalid, or None."""
        valid = self.fast.is_valid(value)
        if first and self.reference.is_valid(value) != valid:
            return f"jsonschema-rs says valid = {valid}, jsonschema the opposite"
        if valid:
            return None
        err = jsonschema.exceptions.best_match(self.reference.iter_errors(value))
        if err is None:
            return "jsonschema-rs rejects it, jsonschema accepts it"
        path = "/".join(str(p) for p in err.absolute_path) or "(root)"
        return f"at {path}: {err.message}"


def compile_schema(schema: Any, chk: Checker) -> Ros2Codec | JsonValidator | None:
    """A validator (JSON Schema) or codec (ros2msg) for the schema record `schema`, or None
    (after reporting) if unusable."""
    where = f"schema {schema.id} '{schema.name}'"
    if schema.encoding == "ros2msg":
        try:
            return Ros2Codec(schema.name, bytes(schema.data).decode())
        except Exception as e:
            chk.fail("schema", f"{where}: not a usable ros2msg schema: {e!r}")
            return None
    if schema.encoding != "jsonschema":
        chk.fail("schema", f"{where}: encoding '{schema.encoding}', expected 'jsonschema' "
                           f"or 'ros2msg'")
        return None
    try:
        doc = json.loads(bytes(schema.data))
    except ValueError as e:
        chk.fail("schema", f"{where}: not JSON: {e}")
        return None
    cls = validator_for(doc, default=jsonschema.Draft202012Validator)
    try:
        cls.check_schema(doc)
    except jsonschema.SchemaError as e:
        chk.fail("schema", f"{where}: not a valid {cls.__name__} schema: {e.message}")
        return None
    try:
        return JsonValidator(doc, cls(doc))
    except (ValueError, jsonschema_rs.ValidationError) as e:
        chk.fail("schema", f"{where}: jsonschema-rs cannot compile it: {e}")
        return None


def decode_cdr(codec: Ros2Codec, data: bytes, where: Callable[[], str], chk: Checker,
               first: bool) -> dict[str, Any] | None:
    """The decoded message as a dict of its fields, or None after reporting. Decoding checks
    that the fields encode back to the same bytes (tests/cdr_layout.py); the first message of
    a channel is decoded by `mcap-ros2-support` too."""
    try:
        value = codec.codec.decode(data)
    except CdrError as e:
        chk.fail("cdr", f"{where()}: {len(data)} bytes are not the CDR of the schema: {e}")
        return None
    if first:
        try:
            reference = as_fields(codec.reference(data))
        except Exception as e:
            chk.fail("cdr", f"{where()}: mcap-ros2-support cannot decode it: {e!r}")
            return None
        if reference != value:
            chk.fail("cdr", f"{where()}: decoded as {value}, mcap-ros2-support says {reference}")
            return None
    return value


class Reading:
    """Everything gathered from one pass over the messages."""

    def __init__(self):
        self.messages = 0
        self.per_topic = defaultdict(int)
        self.topics = set()  # every channel's topic, with or without messages
        self.truth_steps = []
        self.first_sequence: dict[str, int] = {}  # topic -> sequence of its first message
        self.vehicle_steps = defaultdict(list)  # topic -> steps
        self.metadata = {}  # name -> dict
        self.attachments = {}  # name -> (media_type, bytes)
        self.summary_count = None
        self.validated = 0  # messages decoded and valid against their schema
        # records the plant refused for what they said (events `fault_detected` by
        # `wrong_step` / `wrong_vehicle`): (vehicle, by, what the record said)
        self.refused: set[tuple[int, str, int]] = set()
        self.wrong_vehicle: list[tuple[int, Any, str]] = []  # topic's vehicle, field, where


def check_message(schema: Any, channel: Any, message: Any, validators: dict[int, Any],
                  state: dict[int, tuple[int, int | None]], rd: Reading, chk: Checker,
                  expect_vehicles: int | None) -> None:
    topic = channel.topic
    rd.messages += 1
    rd.per_topic[topic] += 1
    n = rd.per_topic[topic]

    def where() -> str:
        return f"{topic} #{n}"

    last_seq, last_time = state.get(channel.id, (None, None))
    if last_seq is None:
        # 1 unless the file is a later part of a split recording (checked once it is read)
        rd.first_sequence[topic] = message.sequence
    elif message.sequence != last_seq + 1:
        chk.fail("sequence", f"{where()}: sequence {message.sequence}, expected {last_seq + 1}")
    if message.log_time != message.publish_time:
        chk.fail("time", f"{where()}: log_time {message.log_time} != publish_time "
                         f"{message.publish_time}")
    if last_time is not None and message.log_time < last_time:
        chk.fail("time", f"{where()}: log_time {message.log_time} goes back from {last_time}")
    state[channel.id] = (message.sequence, message.log_time)

    if schema is None:
        chk.fail("schema", f"{where()}: channel {channel.id} has no schema")
        return
    validator = validators.get(schema.id)  # None: an unusable schema, reported already
    if validator is None:
        return
    if channel.message_encoding == "cdr":
        value = decode_cdr(validator, message.data, where, chk, n == 1)
        if value is None:
            return
    else:
        try:
            value = json.loads(message.data)
        except ValueError as e:
            chk.fail("json", f"{where()}: not JSON: {e}")
            return
        error = validator.error(value, n == 1)
        if error is not None:
            chk.fail("invalid", f"{where()}: against '{schema.name}' {error}")
            return
    rd.validated += 1
    if not isinstance(value, dict):
        return

    if topic == "/plant/truth":
        step = value.get("step")
        rd.truth_steps.append(step)
        t = value.get("t")
        if isinstance(t, (int, float)) and message.log_time != max(0, round(t * 1e9)):
            chk.fail("time", f"{where()}: log_time {message.log_time} is not t = {t} s")
        if expect_vehicles is not None:
            ids = [v.get("id") for v in value.get("vehicles", [])]
            if ids != list(range(expect_vehicles)):
                chk.fail("truth", f"{where()}: vehicle ids {ids}, expected 0..{expect_vehicles - 1}")
            ids = [e.get("id") for e in value.get("errors", [])]
            if ids != list(range(1, expect_vehicles)):
                chk.fail("truth", f"{where()}: error ids {ids}, expected 1..{expect_vehicles - 1}")
        return
    if topic == "/platoon/events":
        # logged at its time, or later when it reached the recorder after a later event
        t = value.get("t")
        if isinstance(t, (int, float)) and message.log_time < max(0, round(t * 1e9)):
            chk.fail("time", f"{where()}: log_time {message.log_time} is before t = {t} s")
    if topic == "/platoon/events" and value.get("kind") == "fault_detected":
        detail = value.get("detail") or {}
        if isinstance(detail, str):  # platoon_msgs/msg/Event (the ros2 profile): JSON text
            try:
                detail = json.loads(detail)
            except ValueError as e:
                chk.fail("event", f"{where()}: detail is not JSON: {e}")
                detail = {}
        detection = detail.get("detection") or {}
        if detection.get("by") in ("wrong_step", "wrong_vehicle"):
            rd.refused.add((value.get("vehicle"), detection["by"], detection.get("got")))
    m = VEHICLE_TOPIC.match(topic)
    if m:
        if value.get("vehicle") != int(m.group(1)):
            rd.wrong_vehicle.append((int(m.group(1)), value.get("vehicle"), where()))
        rd.vehicle_steps[topic].append(value.get("step"))


def read_finished(path, chk, expect_vehicles):
    rd = Reading()
    validators, state = {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        try:
            summary = reader.get_summary()
        except Exception as e:  # no footer: a killed writer
            chk.fail("file", f"{path}: cannot read the summary ({e}); unfinished? try --partial")
            return rd
        if summary is None:
            chk.fail("file", f"{path}: the file has no summary section")
        else:
            for sid, schema in summary.schemas.items():
                validators[sid] = compile_schema(schema, chk)
            ros2 = reader.get_header().profile == "ros2"
            for ch in summary.channels.values():
                rd.topics.add(ch.topic)
                check_channel(ch, summary.schemas, chk)
                if ros2 and ch.message_encoding != "cdr":
                    chk.fail("profile", f"{ch.topic}: message encoding {ch.message_encoding!r} "
                                        "in a file of profile 'ros2' (every channel is cdr)")
            if summary.statistics is not None:
                rd.summary_count = summary.statistics.message_count
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if schema is not None and schema.id not in validators:
                    validators[schema.id] = compile_schema(schema, chk)
                rd.topics.add(channel.topic)
                check_message(schema, channel, message, validators, state, rd, chk, expect_vehicles)
            for md in reader.iter_metadata():
                rd.metadata[md.name] = dict(md.metadata)
            for att in reader.iter_attachments():
                rd.attachments[att.name] = (att.media_type, bytes(att.data))
        except McapError as e:
            chk.fail("file", f"{path}: read error after {rd.messages} messages: {e}")
    return rd


def check_channel(ch, schemas, chk):
    if ch.schema_id == 0 or ch.schema_id not in schemas:
        chk.fail("channel", f"{ch.topic}: no schema (id {ch.schema_id})")
        return
    schema_encoding = schemas[ch.schema_id].encoding
    expected = ENCODINGS.get(schema_encoding)
    if ch.message_encoding != expected:
        chk.fail("channel", f"{ch.topic}: message encoding '{ch.message_encoding}' with schema "
                            f"encoding '{schema_encoding}', expected 'json' with 'jsonschema' "
                            f"or 'cdr' with 'ros2msg'")


def read_partial(path, chk, expect_vehicles):
    """One linear pass over the records, stopping quietly at the first incomplete one."""
    rd = Reading()
    validators, state, schemas, channels = {}, {}, {}, {}
    with open(path, "rb") as f:
        records = StreamReader(f, skip_magic=False, validate_crcs=False).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except Exception as e:
                print(f"note: {path}: reading stops after {rd.messages} messages: {e!r}")
                break
            if isinstance(record, Schema):
                schemas[record.id] = record
                validators[record.id] = compile_schema(record, chk)
            elif isinstance(record, Channel):
                channels[record.id] = record
                rd.topics.add(record.topic)
                check_channel(record, schemas, chk)
            elif isinstance(record, Message):
                ch = channels.get(record.channel_id)
                if ch is None:
                    chk.fail("channel", f"message on unknown channel {record.channel_id}")
                    continue
                check_message(schemas.get(ch.schema_id), ch, record, validators, state, rd, chk,
                              expect_vehicles)
            elif isinstance(record, Metadata):
                rd.metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Attachment):
                rd.attachments[record.name] = (record.media_type, bytes(record.data))
    return rd


def check_expectations(rd: Reading, chk: Checker, steps: int | None, vehicles: int | None,
                       complete_agents: bool, partial: bool, external: set[int],
                       thinned: dict[str, int] | None = None) -> None:
    thinned = thinned or {}
    if vehicles is not None:
        for topic in sorted(rd.topics):
            m = VEHICLE_TOPIC.match(topic)
            if m and int(m.group(1)) >= vehicles:
                chk.fail("topics", f"{topic}: vehicle {m.group(1)} outside 0..{vehicles - 1}")
        if "/vehicle/0/observer" in rd.topics:
            chk.fail("topics", "/vehicle/0/observer: the leader has no observer")
    if steps is None:
        # what the file holds: whole steps 0..N-1, N = the truth messages (of a thinned truth,
        # the steps up to the last one the file has)
        steps, complete_agents = len(rd.truth_steps), False
        if "/plant/truth" in thinned:
            # the last step any whole per-step stream (or the truth) has
            last = [rd.truth_steps[-1]] if rd.truth_steps else []
            last += [max(got) for t, got in rd.vehicle_steps.items() if t not in thinned and got]
            steps = max(last) + 1 if last else 0
    # a killed writer's file may end inside its last step: that step may lack messages
    whole = max(0, steps - 1) if partial else steps
    plant_topics: list[str] = []
    agent_topics: list[str] = []
    built_in_topics: list[str] = []  # of the built-in agents
    if vehicles is not None:
        for i in range(vehicles):
            plant_topics += [f"/vehicle/{i}/{s}" for s in PLANT_STREAMS]
            mine = [f"/vehicle/{i}/{s}" for s in AGENT_STREAMS]
            if i > 0:
                mine.append(f"/vehicle/{i}/observer")
            agent_topics += mine
            if i not in external:
                built_in_topics += mine
    else:
        chk.fail("args", "the counts need --expect-vehicles (or the metadata key `followers`)")
    exact = ["/plant/truth"] + ([] if partial else plant_topics)
    exact += built_in_topics if complete_agents and not partial else []
    # a topic the recording thins (metadata `recording`, `thinned`: every N-th message kept,
    # 0 none) has its own counts
    for topic, n in sorted(thinned.items()):
        got = rd.per_topic.get(topic, 0)
        if n == 0 and got != 0:
            chk.fail("thinned", f"{topic}: left out, yet {got} messages")
        if n > 0 and got > -(-steps // n):
            chk.fail("thinned", f"{topic}: {got} messages, more than 1 in {n} of {steps} steps")
    exact = [t for t in exact if t not in thinned]
    plant_topics = [t for t in plant_topics if t not in thinned]
    truth_every = thinned.get("/plant/truth", 1)
    if truth_every > 1:
        if rd.truth_steps != list(range(0, steps, truth_every))[: len(rd.truth_steps)]:
            chk.fail("steps", f"/plant/truth: not every {truth_every}-th step from 0")
        if not partial and len(rd.truth_steps) != -(-steps // truth_every):
            chk.fail("count", f"/plant/truth: {len(rd.truth_steps)} messages, expected "
                              f"{-(-steps // truth_every)} (every {truth_every}-th of {steps})")
    for topic in exact:
        n = rd.per_topic.get(topic, 0)
        if n != steps:
            chk.fail("count", f"{topic}: {n} messages, expected {steps}")
    if "/plant/truth" not in thinned and rd.truth_steps != list(range(steps)):
        bad = next((k for k, s in enumerate(rd.truth_steps) if s != k), len(rd.truth_steps))
        got = rd.truth_steps[bad] if bad < len(rd.truth_steps) else "end"
        chk.fail("steps", f"/plant/truth: steps are not 0..{steps - 1} in order "
                          f"(message {bad + 1} has step {got})")
    for topic in plant_topics + agent_topics:
        got = rd.vehicle_steps.get(topic, [])
        v = int(VEHICLE_TOPIC.match(topic).group(1))
        for by_v, by, said in rd.refused:
            if topic in agent_topics and (by_v, by) == (v, "wrong_step") and said in got:
                # a refused record is filed under its stream with the step it said
                got = list(got)
                got.remove(said)
        if topic in exact and len(got) == steps and sorted(got) != list(range(steps)):
            missing = sorted(set(range(steps)) - set(got))[:5]
            chk.fail("steps", f"{topic}: not one message per step 0..{steps - 1} "
                              f"(missing e.g. {missing})")
        if topic in plant_topics and not set(range(whole)) <= set(got):
            missing = sorted(set(range(whole)) - set(got))[:5]
            chk.fail("steps", f"{topic}: lacks steps of 0..{whole - 1} (e.g. {missing})")
        if topic not in exact:
            if len(set(got)) != len(got) or any(not 0 <= s < steps for s in got):
                chk.fail("steps", f"{topic}: a step twice or outside 0..{steps - 1}")


def check_vehicle_fields(rd: Reading, chk: Checker) -> None:
    """Every per-vehicle message names its topic's vehicle, but a record the plant refused for
    naming another."""
    for v, field, where in rd.wrong_vehicle:
        if (v, "wrong_vehicle", field) not in rd.refused:
            chk.fail("vehicle", f"{where}: field vehicle = {field}")


def external_agents(meta: dict[str, str] | None) -> set[int]:
    """The vehicles an agent program of the scenario's `[[agents]]` drives: what it publishes
    is up to it (the protocol asks for the control only)."""
    try:
        resolved = tomllib.loads((meta or {}).get("resolved_toml", ""))
    except tomllib.TOMLDecodeError:
        return set()
    return {a.get("vehicle") for a in resolved.get("agents", []) if isinstance(a, dict)}


def faulted_or_realtime(meta):
    """True when an agent may have left steps out: the run has faults or ran in real time."""
    if meta is None:
        return True
    if meta.get("mode") == "realtime":
        return True
    try:
        resolved = tomllib.loads(meta.get("resolved_toml", ""))
    except tomllib.TOMLDecodeError:
        return True
    return bool(resolved.get("faults"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file")
    ap.add_argument("--expect-steps", type=int, metavar="N")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--expect-vehicles", type=int, metavar="V",
                   help="vehicles in all, leader included (ids 0..V-1)")
    g.add_argument("--expect-followers", type=int, metavar="n",
                   help="followers (ids 1..n), same as --expect-vehicles n+1")
    ap.add_argument("--partial", action="store_true",
                    help="the file is unfinished: read linearly up to the first incomplete record")
    ap.add_argument("-v", "--verbose", action="store_true", help="print messages per topic")
    args = ap.parse_args(argv)

    vehicles = args.expect_vehicles
    if args.expect_followers is not None:
        vehicles = args.expect_followers + 1
    chk = Checker()
    try:
        read = read_partial if args.partial else read_finished
        rd = read(args.file, chk, vehicles)
    except (OSError, McapError) as e:
        print(f"FAILED: {args.file}: {e}")
        return 1

    meta = rd.metadata.get("scenario")
    if meta is None:
        chk.fail("metadata", "no metadata record named 'scenario'")
    else:
        for key in ("name", "seed", "followers", "resolved_toml"):
            if key not in meta:
                chk.fail("metadata", f"metadata 'scenario' lacks key '{key}'")
        followers = meta.get("followers", "")
        if followers.isdigit():
            if vehicles is None:
                vehicles = int(followers) + 1
            elif int(followers) + 1 != vehicles:
                chk.fail("metadata", f"metadata says {followers} followers ({int(followers) + 1} "
                                     f"vehicles), expected {vehicles} vehicles")
        elif "followers" in meta:
            chk.fail("metadata", f"metadata 'followers' = {followers!r} is not a number")
    if "scenario.toml" not in rd.attachments:
        chk.fail("attachment", "no attachment named 'scenario.toml'")
    if rd.summary_count is not None and rd.summary_count != rd.messages:
        chk.fail("count", f"summary counts {rd.summary_count} messages, read {rd.messages}")
    check_vehicle_fields(rd, chk)
    try:
        thinned = json.loads(rd.metadata.get("recording", {}).get("thinned", "{}"))
    except json.JSONDecodeError:
        chk.fail("metadata", "metadata 'recording' key 'thinned' is not JSON")
        thinned = {}
    # a part of a split recording (`run --split-duration/--split-size`, metadata record
    # `split`) holds the steps from its `first_step` on: counted from there
    split = rd.metadata.get("split")
    for topic, seq in sorted(rd.first_sequence.items()):
        if seq != 1 and (split is None or split.get("part") == "0"):
            chk.fail("sequence", f"{topic} #1: sequence {seq}, expected 1")
    if split is not None:
        try:
            first = int(split.get("first_step", ""))
        except ValueError:
            chk.fail("metadata", f"metadata 'split' key 'first_step' is not a number: {split}")
            first = 0
        rd.truth_steps = [s - first if isinstance(s, int) else s for s in rd.truth_steps]
        for topic, got in rd.vehicle_steps.items():
            rd.vehicle_steps[topic] = [s - first if isinstance(s, int) else s for s in got]
    check_expectations(rd, chk, args.expect_steps, vehicles, not faulted_or_realtime(meta),
                       args.partial, external_agents(meta), thinned)

    if args.verbose:
        for topic in sorted(rd.topics):
            print(f"{rd.per_topic.get(topic, 0):10d}  {topic}")
    if chk.failures:
        for line in chk.sorted_failures():
            print(f"FAILED: {line}")
        total = sum(chk.kind_counts.values())
        print(f"{rd.messages} messages, {len(rd.topics)} topics, {total} failures")
        return 1
    print(f"{rd.messages} messages, {len(rd.topics)} topics, all valid ({rd.validated} validated)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
