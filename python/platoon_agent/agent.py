"""A vehicle of a platoon run in Python: the agent loop of docs/AGENT-PROTOCOL.md.

`run(step)` does everything but the control law: it joins the run, answers the announcement,
waits for each step's sensor sample, keeps the neighbours' beacons and hands the step function
the newest usable ones, publishes the beacon, the record and the control in the protocol's
order, and returns at the Stop. It mirrors the built-in agent (`vehicle-agent/src/process.rs`).
"""

from __future__ import annotations

import ctypes
import os
import signal
import struct
import sys
import time
import tomllib
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Optional, Protocol, Sequence, Union

from platoon_agent.faults import FaultSchedule, rust_round
from platoon_agent.geometry import Arc, relative_errors
from platoon_agent.layouts import (
    PROTOCOL_VERSION,
    AgentRecord,
    Beacon,
    Control,
    ControlMsg,
    ObserverTelemetry,
    SensorSample,
)
from platoon_agent.noise import ReportedOmega

__all__ = [
    "Agent",
    "AgentCore",
    "BeaconLink",
    "Env",
    "PHASE_ANNOUNCE",
    "PHASE_CONTROL",
    "PHASE_JOIN",
    "PHASE_STOP",
    "StepFunction",
    "StepResult",
    "env",
    "load_env",
    "run",
]

PHASE_CONTROL = 0
PHASE_ANNOUNCE = 1
PHASE_STOP = 2
PHASE_JOIN = 3

#: The longest a wait blocks before it looks at the parent process and SIGTERM [s].
WAIT_SLICE = 0.2
#: How long the agent waits for the run's services and for the plant [s].
JOIN_TIMEOUT = 30.0

_memmove = ctypes.memmove
_addressof = ctypes.addressof


# ------------------------------------------------------------------------------------------
# The environment the supervisor gives an agent


@dataclass(frozen=True)
class Env:
    """What the supervisor tells an agent (section 11), with the scenario keys it needs."""

    #: The vehicle id i (0 = the leader).
    vehicle: int
    #: n = `platoon.followers`; vehicles are 0..n.
    followers: int
    #: `time.dt`, the control period [s].
    dt: float
    #: This vehicle's look-ahead l of (2) [m]: its `[[vehicles]]` entry's `look_ahead`, else
    #: `platoon.look_ahead`.
    look_ahead: float
    #: `lockstep` or `realtime`.
    mode: str
    #: The plant's protocol version.
    protocol: int
    #: iceoryx2 `global.prefix` and `global.root_path` of the run.
    iox_prefix: str
    iox_root: str
    #: The resolved scenario, as `tomllib` reads it: every key is there.
    scenario: Mapping[str, Any] = field(repr=False)
    seed: int = 0
    #: `degraded.stale_after` in control periods (at least 1).
    stale_steps: int = 1
    #: How old a beacon may be and still be looked at [control periods].
    window: int = 2
    #: The V2V and delay faults the agent carries out itself.
    faults: FaultSchedule = field(default=None, repr=False)  # type: ignore[assignment]
    #: This vehicle's gains, a `[controller]` table: its `[[vehicles]]` entry's `gains` (the
    #: resolved scenario holds the whole table), else the platoon's `[controller]`.
    controller: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @property
    def is_leader(self) -> bool:
        return self.vehicle == 0

    @property
    def is_tail(self) -> bool:
        return self.vehicle == self.followers


def _scenario_from(value: str) -> dict[str, Any]:
    """`PLATOON_SCENARIO` is the path of the resolved scenario's TOML file, or its text."""
    if "\n" not in value and os.path.isfile(value):
        with open(value, "rb") as f:
            return tomllib.load(f)
    return tomllib.loads(value)


def load_env(environ: Optional[Mapping[str, str]] = None) -> Env:
    """The agent's environment from `environ` (default: `os.environ`)."""
    e = os.environ if environ is None else environ

    def need(name: str) -> str:
        try:
            return e[name]
        except KeyError:
            raise RuntimeError(
                f"{name} is not set: this program is started by `platoon run --agent`"
            ) from None

    scenario = _scenario_from(need("PLATOON_SCENARIO"))
    vehicle = int(need("PLATOON_VEHICLE"))
    own: Mapping[str, Any] = next(
        (v for v in scenario.get("vehicles", []) if v.get("id") == vehicle), {}
    )
    dt = float(scenario["time"]["dt"])
    faults = FaultSchedule(scenario)
    stale_steps = max(1, int(rust_round(float(scenario["degraded"]["stale_after"]) / dt)))
    return Env(
        vehicle=vehicle,
        followers=int(scenario["platoon"]["followers"]),
        dt=dt,
        look_ahead=float(own.get("look_ahead", scenario["platoon"]["look_ahead"])),
        mode=e.get("PLATOON_MODE", "lockstep"),
        protocol=int(e.get("PLATOON_PROTOCOL", str(PROTOCOL_VERSION))),
        iox_prefix=need("PLATOON_IOX_PREFIX"),
        iox_root=e.get("PLATOON_IOX_ROOT", "/dev/shm/platoon-iceoryx2/"),
        scenario=scenario,
        seed=int(scenario.get("seed", 0)),
        stale_steps=stale_steps,
        window=max(stale_steps, faults.max_link_delay + 1) + 1,
        faults=faults,
        controller=own.get("gains", scenario["controller"]),
    )


_ENV: Optional[Env] = None


def env() -> Env:
    """The agent's environment (read once)."""
    global _ENV
    if _ENV is None:
        _ENV = load_env()
    return _ENV


# ------------------------------------------------------------------------------------------
# Beacons


class BeaconLink:
    """The beacons of one neighbour as the receiver holds them (`vehicle_agent::BeaconLink`):
    in sending order, repeats ignored, the newest `window + 2` kept. The structures are reused:
    a beacon handed out is valid until `window + 2` newer ones came in."""

    __slots__ = (
        "sender",
        "receiver",
        "window",
        "faults",
        "capacity",
        "history",
        "spare",
        "last",
    )

    def __init__(
        self, sender: int, receiver: int, window: int, faults: Optional[FaultSchedule] = None
    ) -> None:
        self.sender = sender
        self.receiver = receiver
        self.window = window
        self.faults = faults if faults is not None and not faults.nominal_links else None
        self.capacity = window + 2
        #: (sent_after, beacon, its address), oldest first
        self.history: deque[tuple[int, Beacon, int]] = deque()
        self.spare = [(b, _addressof(b)) for b in (Beacon() for _ in range(self.capacity + 1))]
        #: sent_after of the newest beacon kept
        self.last = -2

    def receive_from(self, address: int) -> None:
        """A beacon came in, at `address` (a sample's payload): copied if it is newer."""
        spare = self.spare
        b, a = spare[-1]
        _memmove(a, address, 56)
        s = -1 if b.announce else b.step
        if s <= self.last:
            return
        self.last = s
        spare.pop()
        h = self.history
        if len(h) == self.capacity:
            _, old, old_a = h.popleft()
            spare.append((old, old_a))
        h.append((s, b, a))

    def receive(self, beacon: Beacon) -> None:
        """A beacon came in (copied if it is newer than the last one)."""
        self.receive_from(_addressof(beacon))

    def clear(self) -> None:
        h = self.history
        while h:
            _, b, a = h.popleft()
            self.spare.append((b, a))
        self.last = -2

    def visible(self, k: int) -> Optional[tuple[Beacon, int]]:
        """The newest beacon that has arrived by step `k` and was not lost, with its age in
        control periods (1: sent after step k-1), among those at most `window` old. A beacon
        sent after step s arrives at s + 1 + the V2V delay; one of step k or later is never
        used (it is kept for later steps)."""
        window = self.window
        faults = self.faults
        h = self.history
        if not h:
            return None
        if faults is None:
            # nominal links: the newest beacon, unless it is of step k or later
            s, b, _ = h[-1]
            age = k - s
            if age >= 1:
                return (b, age) if age <= window else None
        for s, b, _ in reversed(h):
            age = k - s
            if age < 1:
                continue
            if age > window:
                return None
            if faults is not None:
                if s + 1 + faults.link(self.sender, s).delay_steps > k:
                    continue
                if faults.beacon_lost(self.sender, self.receiver, s):
                    continue
            return b, age
        return None


# ------------------------------------------------------------------------------------------
# The user's side

#: What a step returns: the control (its `step` and `vehicle` are filled in), or the control
#: and the own errors (e_x, e_y, e_theta) of (3) for the beacon (else the errors with the
#: alpha of (2) that the built-in followers use, `geometry.Arc`).
StepResult = Union[Control, tuple[Control, Sequence[float]]]
StepFunction = Callable[[SensorSample, Optional[Beacon], Optional[Beacon]], StepResult]


class Agent:
    """A vehicle as a class: override `step`, and `announce` if the announcement's errors
    should not be those (3) of a target straight behind the predecessor (alpha = 0).

    Set `telemetry` to an `ObserverTelemetry` to have it recorded (followers only): the loop
    fills its `step` and `vehicle`."""

    telemetry: Optional[ObserverTelemetry] = None

    def __init__(self, env: Env) -> None:
        self.env = env

    def announce(self, sensor: SensorSample) -> Optional[Sequence[float]]:
        """The errors (3) of the announcement beacon (`None`: alpha = 0)."""
        return None

    def step(
        self, sensor: SensorSample, predecessor: Optional[Beacon], rear: Optional[Beacon]
    ) -> StepResult:
        """Step `sensor.step`: the sample, and the newest fresh beacon of the predecessor and
        of the rear neighbour (`None`: missing or older than `degraded.stale_after`)."""
        raise NotImplementedError


class _Stepper(Protocol):
    telemetry: Optional[ObserverTelemetry]

    def announce(self, sensor: SensorSample) -> Optional[Sequence[float]]: ...

    def step(
        self, sensor: SensorSample, predecessor: Optional[Beacon], rear: Optional[Beacon]
    ) -> StepResult: ...


class _FunctionAgent(Agent):
    """A step function as an `Agent`."""

    def __init__(self, env: Env, fn: StepFunction) -> None:
        super().__init__(env)
        self.fn = fn

    def step(
        self, sensor: SensorSample, predecessor: Optional[Beacon], rear: Optional[Beacon]
    ) -> StepResult:
        return self.fn(sensor, predecessor, rear)


# ------------------------------------------------------------------------------------------
# The loop


class Terminated(SystemExit):
    """SIGTERM, or the parent process (the supervisor) is gone: the agent exits with 1."""


_TERMINATE = False
#: The parent (the supervisor), as early as it can be read: the agent ends when it is gone.
_PPID = os.getppid()


def _on_sigterm(signum: int, frame: Any) -> None:
    global _TERMINATE
    _TERMINATE = True


class _Ports:
    """The node and one port per service (section 3)."""

    def __init__(self, e: Env, record: bool, rear: bool, check: Callable[[], None]) -> None:
        import iceoryx2 as iox2  # type: ignore[import-untyped, import-not-found, unused-ignore]

        self.iox2 = iox2
        iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
        c = iox2.config.default()
        c.global_cfg.prefix = iox2.FileName.new(e.iox_prefix)
        c.global_cfg.root_path = iox2.Path.new(e.iox_root)
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(f"python-agent-{e.vehicle}"))
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .config(c)
            .create(iox2.ServiceType.Ipc)
        )
        self.check = check
        i = e.vehicle
        sensor = self._open(f"platoon/sensor/{i}", SensorSample)
        v2v = self._open(f"platoon/v2v/{i}", Beacon)
        control = self._open(f"platoon/control/{i}", ControlMsg)
        rec = self._open(f"platoon/record/{i}", AgentRecord) if record else None
        self.pred = None
        self.rear = None
        if i > 0:
            self.pred = self._open(f"platoon/v2v/{i - 1}", Beacon).subscriber_builder().create()
        if rear and i < e.followers:
            self.rear = self._open(f"platoon/v2v/{i + 1}", Beacon).subscriber_builder().create()
        tick = self._open_event("platoon/tick")
        done = self._open_event("platoon/done")
        retry = iox2.BackpressureStrategy.RetryUntilDelivered
        self.sensor = sensor.subscriber_builder().create()
        self.v2v = v2v.publisher_builder().backpressure_strategy(retry).create()
        self.record = (
            rec.publisher_builder().backpressure_strategy(retry).create() if rec else None
        )
        self.control = control.publisher_builder().backpressure_strategy(retry).create()
        self.tick = tick.listener_builder().create()
        self.done = done.notifier_builder().create()
        self.control_service = control

    def _retry(self, what: str, make: Callable[[], Any]) -> Any:
        give_up = time.monotonic() + JOIN_TIMEOUT
        while True:
            try:
                return make()
            except Exception as err:  # the service does not exist yet
                if time.monotonic() > give_up:
                    raise RuntimeError(f"cannot open {what}: {err!r}") from err
            self.check()
            time.sleep(0.005)

    def _open(self, name: str, payload: type) -> Any:
        iox2 = self.iox2
        service = iox2.ServiceName.new(name)
        return self._retry(
            name,
            lambda: self.node.service_builder(service).publish_subscribe(payload).open(),
        )

    def _open_event(self, name: str) -> Any:
        iox2 = self.iox2
        service = iox2.ServiceName.new(name)
        return self._retry(name, lambda: self.node.service_builder(service).event().open())


def _sender(publisher: Any, size: int) -> Callable[[int], None]:
    """Sends `size` bytes from an address: loan, copy, send (no per-call type checks)."""
    loan = getattr(publisher, "__loan_uninit")

    def send(address: int) -> None:
        s = loan()
        _memmove(s.payload_ptr, address, size)
        getattr(s, "__assume_init")().send()

    return send


def _as_agent(step: Union[StepFunction, type, _Stepper], e: Env) -> _Stepper:
    if isinstance(step, type):
        made: _Stepper = step(e)
        return made
    if hasattr(step, "step"):
        return step  # type: ignore[return-value]
    return _FunctionAgent(e, step)


class AgentCore:
    """Everything of a step but the messaging: the beacon bookkeeping, the call of the user's
    step and the beacon and record it makes. It writes into `record` (an `AgentRecord`, whose
    `control` and `beacon` are what the loop publishes); the tests drive it without a run."""

    def __init__(
        self,
        e: Env,
        agent: _Stepper,
        record: Optional[AgentRecord] = None,
        rear: bool = True,
        coupled_law: bool = False,
    ) -> None:
        i = e.vehicle
        self.env = e
        #: the beacons' `coupled_law` byte: 1 when the vehicle declares it runs the coupled law
        #: of (8) with the errors (3) (`run(..., coupled_law=True)`)
        self.coupled_law = 1 if coupled_law and i > 0 else 0
        self.agent = agent
        self.vehicle = i
        self.rec = rec = record if record is not None else AgentRecord()
        rec.vehicle = i
        self.control = rec.control  # views into `rec`
        self.beacon = rec.beacon
        self.control.vehicle = i
        self.beacon.vehicle = i
        self.beacon.coupled_law = self.coupled_law
        self.pred = BeaconLink(i - 1, i, e.window, e.faults) if i > 0 else None
        self.rear = (
            BeaconLink(i + 1, i, e.window, e.faults) if rear and i < e.followers else None
        )
        self.stale = e.stale_steps
        self.look_ahead = e.look_ahead
        omega_ratio = float(e.scenario.get("noise", {}).get("omega_ratio", 0.0))
        self.reported_omega = ReportedOmega(omega_ratio, e.seed, i)
        self.measure = self.reported_omega.measure
        self.last_errors: Sequence[float] = (0.0, 0.0, 0.0)
        #: alpha of (2) for the default errors, while the step returns none of its own
        tau = float(e.controller.get("curvature_tau", 0.1))
        self.arc: Optional[Arc] = Arc(e.look_ahead, tau, e.dt) if i > 0 else None
        self.last_pred: Optional[tuple[float, float]] = None
        self._tm_addr = _addressof(rec.telemetry)
        self._rec_bytes = memoryview(rec).cast("B")
        #: the ages of the beacons the last step looked at (-1: none)
        self.pred_age = -1
        self.rear_age = -1

    def announce(self, sensor: SensorSample) -> None:
        """The announcement (5.2): the beacon of step -1 (own odometry, and the errors the
        agent's `announce` gives, else (3) with alpha = 0), a zero control."""
        i = self.vehicle
        errors = self.agent.announce(sensor)
        if errors is None:
            errors = self._default_errors(sensor, 0.0)
        b = self.beacon
        b.step = 0
        b.announce = 1
        b.coupled_law = self.coupled_law
        b.v = sensor.v
        b.omega = sensor.omega
        b.e_x, b.e_y, b.e_theta = errors
        c = self.control
        ctypes.memset(_addressof(c), 0, 40)
        c.vehicle = i
        rec = self.rec
        rec.step = 0
        rec.phase = PHASE_ANNOUNCE
        self._no_telemetry()

    def _default_errors(self, sensor: SensorSample, alpha: float) -> Sequence[float]:
        if self.vehicle == 0:
            return (0.0, 0.0, 0.0)
        if sensor.has_predecessor:
            return relative_errors(sensor.predecessor, self.look_ahead, alpha)
        return self.last_errors

    def _no_telemetry(self) -> None:
        rec = self.rec
        if rec.has_telemetry:
            ctypes.memset(self._tm_addr, 0, _TM_SIZE)
            rec.has_telemetry = 0

    def step(self, sensor: SensorSample) -> None:
        """Step `sensor.step` with the beacons received so far: the user's step, then the
        control and beacon in `rec`."""
        k = sensor.step
        pred = rear = None
        stale = self.stale
        if self.pred is not None:
            seen = self.pred.visible(k)
            if seen is None:
                self.pred_age = -1
            else:
                self.pred_age = seen[1]
                if seen[1] <= stale:
                    pred = seen[0]
        if self.rear is not None:
            seen = self.rear.visible(k)
            if seen is None:
                self.rear_age = -1
            else:
                self.rear_age = seen[1]
                if seen[1] <= stale:
                    rear = seen[0]
        arc = self.arc
        if arc is not None:
            # the predecessor's motion as the built-in followers take it: its fresh beacon,
            # else the last one, else the own speed
            if pred is not None:
                motion = (pred.v, pred.omega)
            else:
                motion = self.last_pred or (sensor.v, 0.0)
            self.last_pred = motion
            arc.update(*motion)
        agent = self.agent
        out = agent.step(sensor, pred, rear)
        c: Control
        if type(out) is tuple:
            c, errors = out
            self.arc = None  # the step gives its own errors
        else:
            c = out  # type: ignore[assignment]
            errors = self._default_errors(sensor, arc.alpha if arc is not None else 0.0)
        self.last_errors = errors
        omega = c.omega
        tm = agent.telemetry
        i = self.vehicle
        if tm is not None and i > 0:
            tm.step = k
            tm.vehicle = i
            _memmove(self._tm_addr, _addressof(tm), _TM_SIZE)
            has_telemetry = 1
        else:
            self._no_telemetry()
            has_telemetry = 0
        # the record from `step` to the end of the beacon in one write (its control and beacon
        # are what the loop publishes)
        e_x, e_y, e_theta = errors
        _RECORD_STEP.pack_into(
            self._rec_bytes,
            8,
            k,
            i,
            PHASE_CONTROL,
            has_telemetry,
            k,
            i,
            c.u,
            omega,
            c.omega_dot,
            k,
            i,
            0,
            self.coupled_law,
            sensor.v,
            self.measure(omega, k),
            e_x,
            e_y,
            e_theta,
        )


#: `AgentRecord` from `step` (offset 8) to the end of `beacon` (offset 120): step, vehicle,
#: phase, has_telemetry, control (step, vehicle, u, omega, omega_dot), beacon (step, vehicle,
#: announce, coupled_law, v, omega, e_x, e_y, e_theta), native byte order, no implicit padding.
_RECORD_STEP = struct.Struct("=QIBB2xQI4x3dQIBB2x5d")
assert _RECORD_STEP.size == 112
for _name, _offset in (("step", 8), ("control", 24), ("beacon", 64)):
    assert getattr(AgentRecord, _name).offset == _offset
_TM_SIZE = ctypes.sizeof(ObserverTelemetry)


class _Timing:
    """`PLATOON_AGENT_TIMING=1`: where a step's wall-clock time goes, printed at the Stop."""

    def __init__(self, vehicle: int) -> None:
        self.vehicle = vehicle
        self.steps = 0
        self.beacons = self.step = self.publish = 0.0
        self.yields = 0
        self.start = time.perf_counter()
        self.end = self.start

    def add(self, t0: float, t1: float, t2: float, t3: float, yields: int) -> None:
        self.steps += 1
        self.beacons += t1 - t0
        self.step += t2 - t1
        self.publish += t3 - t2
        self.yields += yields
        self.end = t3

    def report(self) -> None:
        n = max(self.steps, 1)
        us = 1e6 / n
        total = (self.end - self.start) * us
        busy = (self.beacons + self.step + self.publish) * us
        cpu = os.times()
        print(
            f"platoon_agent: vehicle {self.vehicle}: {self.steps} steps, {total:.1f} us/step: "
            f"beacons {self.beacons * us:.1f}, step {self.step * us:.1f} (the law, the "
            f"beacon and record made), publish {self.publish * us:.1f}, waiting "
            f"{total - busy:.1f} ({self.yields / n:.1f} yields/step); CPU time of the process "
            f"{(cpu.user + cpu.system) * us:.1f} us/step",
            file=sys.stderr,
        )


def run(
    step: Union[StepFunction, type, _Stepper],
    *,
    record: bool = True,
    rear: bool = True,
    coupled_law: bool = False,
    environment: Optional[Env] = None,
    yields: Optional[int] = None,
) -> int:
    """Runs this process as vehicle `PLATOON_VEHICLE` of the run until the plant's Stop, and
    returns the number of steps computed.

    `step` is a function `step(sensor, predecessor, rear) -> Control | (Control, errors)`, an
    `Agent` subclass (made with the `Env`) or an object with `step` (and `announce`). The
    beacon the neighbours get carries the own measured speed, the commanded angular velocity
    with the scenario's odometry noise (`noise.omega_ratio`), and the errors (3) the step
    returned, else those the built-in followers report: with the alpha of (2) from the
    predecessor's low-passed path curvature (`geometry.Arc`). A neighbour ahead that runs C2
    couples them into its own law (8); one that runs the proposed method or C1 only when this
    vehicle declares it runs the coupled law of (8) with the errors (3) (`coupled_law`).

    `record=False` publishes no `AgentRecord`: the vehicle's `/vehicle/<i>/control`, `v2v` and
    `observer` streams are then absent from the recording (section 6).
    `rear=False` does not subscribe to the rear neighbour's beacons (`rear` is always `None`):
    a step that never looks at them saves taking them in.
    `coupled_law=True` declares in the beacons (their `coupled_law` byte) that the vehicle runs
    the coupled law of (8) on the errors (3) the beacons carry, as the built-in proposed method
    and C1 do: only then does a proposed or C1 vehicle ahead couple them into its own (8);
    without (the default) it acts as the tail towards this vehicle (q = 0).
    `yields`: `sched_yield` calls before a wait blocks (default `PLATOON_YIELDS` or 20).

    Raises `Terminated` (exit status 1) on SIGTERM or when the parent process is gone.
    """
    e = environment if environment is not None else env()
    i = e.vehicle
    if i > e.followers:
        raise ValueError(f"vehicle {i} does not exist in a platoon of {e.followers} followers")
    if e.protocol != PROTOCOL_VERSION:
        print(
            f"platoon_agent: the plant speaks protocol {e.protocol}, this package "
            f"{PROTOCOL_VERSION}",
            file=sys.stderr,
        )
    agent = _as_agent(step, e)
    max_yields = (
        int(os.environ.get("PLATOON_AGENT_YIELDS", os.environ.get("PLATOON_YIELDS", "20")))
        if yields is None
        else yields
    )
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_sigterm)
    ppid = _PPID

    def check() -> None:
        if _TERMINATE:
            raise Terminated(f"platoon_agent: vehicle {i}: terminated by SIGTERM")
        if os.getppid() != ppid:
            raise Terminated(f"platoon_agent: vehicle {i}: the parent process is gone")

    ports = _Ports(e, record, rear, check)
    core = AgentCore(e, agent, rear=rear, coupled_law=coupled_law)
    faults = e.faults
    delays = e.mode == "realtime" and bool(faults.delays)

    # every structure is made once; the loop fills them in place
    sensor = SensorSample()
    sensor_addr = _addressof(sensor)
    rec = core.rec
    rec_addr = _addressof(rec)
    beacon_addr = _addressof(core.beacon)
    ctrl_addr = _addressof(core.control)
    msg = ControlMsg()
    msg.protocol = PROTOCOL_VERSION
    msg_addr = _addressof(msg)
    msg_ctrl_addr = _addressof(msg.control)
    send_beacon = _sender(ports.v2v, ctypes.sizeof(Beacon))
    send_record = _sender(ports.record, ctypes.sizeof(AgentRecord)) if ports.record else None
    send_control = _sender(ports.control, ctypes.sizeof(ControlMsg))
    notify = ports.done.notify
    receive_sensor = ports.sensor.receive
    timed_wait = ports.tick.timed_wait
    slice_ = ports.iox2.Duration.from_secs_f64(WAIT_SLICE)
    sched_yield = os.sched_yield
    links = [
        (sub.receive, link.receive_from)
        for sub, link in ((ports.pred, core.pred), (ports.rear, core.rear))
        if sub is not None and link is not None
    ]
    core_step = core.step

    def publish(phase: int) -> None:
        """Beacon, record, control, `done` (section 6)."""
        send_beacon(beacon_addr)
        if send_record is not None:
            rec.seq += 1
            send_record(rec_addr)
        msg.phase = phase
        _memmove(msg_ctrl_addr, ctrl_addr, 40)
        send_control(msg_addr)
        notify()

    # 5.1 join, once the plant listens: a control message only, zeroed; no beacon, no record
    give_up = time.monotonic() + JOIN_TIMEOUT
    control_service = ports.control_service
    while control_service.dynamic_config.number_of_subscribers == 0:
        if time.monotonic() > give_up:
            raise RuntimeError(f"vehicle {i}: the plant did not connect within {JOIN_TIMEOUT} s")
        check()
        time.sleep(0.001)
    msg.phase = PHASE_JOIN
    send_control(msg_addr)
    notify()

    timing = _Timing(i) if os.environ.get("PLATOON_AGENT_TIMING") else None
    clock = time.perf_counter
    steps = 0
    last = -1
    prepare = core.reported_omega.prepare

    def drain() -> None:
        """Takes the neighbours' beacons in."""
        for recv, keep in links:
            while True:
                b = recv()
                if b is None:
                    break
                keep(b.payload_ptr)

    while True:
        # the newest sample, not older than the last step computed
        yielded = 0
        while True:
            newest = None
            while True:
                s = receive_sensor()
                if s is None:
                    break
                newest = s
            if newest is not None:
                _memmove(sensor_addr, newest.payload_ptr, 56)
                newest = None
                if sensor.phase != PHASE_CONTROL or sensor.step > last:
                    break
            if yielded < max_yields:
                yielded += 1
                sched_yield()
                continue
            timed_wait(slice_)
            check()
        phase = sensor.phase
        if phase == PHASE_CONTROL:
            if timing is not None:
                t0 = clock()
            k = sensor.step
            last = k
            drain()
            if timing is not None:
                t1 = clock()
            core_step(sensor)
            if timing is not None:
                t2 = clock()
            if delays:
                d = faults.actuation_delay_steps(i, k)
                if d > 0:
                    time.sleep(d * e.dt)
            publish(PHASE_CONTROL)
            steps += 1
            if timing is not None:
                timing.add(t0, t1, t2, clock(), yielded)
            prepare(k + 1)  # while the others finish the step
        elif phase == PHASE_STOP:
            if timing is not None:
                timing.report()
            return steps
        elif phase == PHASE_ANNOUNCE:
            core.announce(sensor)
            publish(PHASE_ANNOUNCE)
            if timing is not None:
                timing.start = clock()
