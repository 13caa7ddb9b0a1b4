"""The agent's bookkeeping without a run: the environment, which beacons a step gets, and the
beacon and record it makes."""

from __future__ import annotations

import os
import tempfile
import unittest
from typing import Optional

import platoon_agent as pa

from .util import beacon, golden, make_env, sensor


def sent(step: int, v: float = 0.0) -> pa.Beacon:
    """The beacon sent after `step` (-1: the announcement)."""
    return pa.Beacon(step=max(step, 0), announce=int(step < 0), vehicle=2, v=v)


class Environment(unittest.TestCase):
    def test_the_scenario_is_a_path_or_the_text(self) -> None:
        text = golden()["scenario"]
        with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
            f.write(text)
        try:
            from_path = make_env(f.name, 2)
        finally:
            os.unlink(f.name)
        from_text = make_env(text, 2)
        for e in (from_path, from_text):
            self.assertEqual((e.vehicle, e.followers, e.dt, e.look_ahead), (2, 6, 0.001, 0.5))
            self.assertEqual((e.stale_steps, e.window, e.seed, e.mode), (5, 6, 1, "lockstep"))
        self.assertFalse(from_text.is_leader or from_text.is_tail)
        self.assertTrue(make_env(text, 6).is_tail and make_env(text, 0).is_leader)

    def test_a_vehicle_of_its_own_has_its_look_ahead_and_gains_and_the_others_the_platoons(
        self,
    ) -> None:
        text = golden()["scenario"]
        self.assertEqual(make_env(text, 3).controller["c3"]["k_x"], 1.5)
        # a resolved `[[vehicles]]` entry holds the whole `[controller]` table as its gains
        table = text[text.index("[controller]") : text.index("[metrics]")]
        table = table.replace("[controller", "[vehicles.gains").replace(
            "[vehicles.gains.c3]\nk_x = 1.5", "[vehicles.gains.c3]\nk_x = 2.5"
        )
        mixed = f"{text}\n[[vehicles]]\nid = 3\nlook_ahead = 0.4\n\n{table}"
        own, other = make_env(mixed, 3), make_env(mixed, 2)
        self.assertEqual((own.look_ahead, own.controller["c3"]["k_x"]), (0.4, 2.5))
        self.assertEqual(own.controller["proposed"], other.controller["proposed"])
        self.assertEqual((other.look_ahead, other.controller["c3"]["k_x"]), (0.5, 1.5))

    def test_a_missing_variable_is_named(self) -> None:
        with self.assertRaisesRegex(RuntimeError, "PLATOON_VEHICLE"):
            pa.load_env({"PLATOON_SCENARIO": golden()["scenario"]})


class Visibility(unittest.TestCase):
    def test_the_previous_steps_beacon_is_used_and_the_announcement_stands_for_step_minus_1(
        self,
    ) -> None:
        link = pa.BeaconLink(2, 3, 5)
        self.assertIsNone(link.visible(0))
        link.receive(sent(-1))
        b, age = link.visible(0)  # type: ignore[misc]
        self.assertEqual((b.announce, age), (1, 1))
        for k in range(20):
            link.receive(sent(k, float(k)))
            # a beacon of the current step is there, but not used before the next step
            b, age = link.visible(k)  # type: ignore[misc]
            self.assertEqual((b.step, b.announce, age), (max(k - 1, 0), int(k == 0), 1))
        # a silent sender: the beacons age, then fall out of the window
        self.assertEqual(link.visible(24)[1], 5)  # type: ignore[index]
        self.assertIsNone(link.visible(25))

    def test_repeats_and_older_beacons_are_ignored_and_the_newest_window_plus_2_kept(
        self,
    ) -> None:
        link = pa.BeaconLink(2, 3, 3)
        for k in range(10):
            link.receive(sent(k, float(k)))
            link.receive(sent(k, -1.0))  # a repeat
            link.receive(sent(k - 2, -2.0))  # an older one
        self.assertEqual([b.step for _, b, _ in link.history], [5, 6, 7, 8, 9])
        self.assertEqual([b.v for _, b, _ in link.history], [5.0, 6.0, 7.0, 8.0, 9.0])
        # the received beacon was copied: changing the original changes nothing
        original = sent(10, 10.0)
        link.receive(original)
        original.v = 99.0
        self.assertEqual(link.visible(11)[0].v, 10.0)  # type: ignore[index]
        link.clear()
        self.assertIsNone(link.visible(11))


class Core(unittest.TestCase):
    def env(self, vehicle: int = 3) -> pa.Env:
        return make_env(golden()["scenario"], vehicle)

    def test_a_step_gets_the_fresh_beacons_and_none_once_they_are_stale(self) -> None:
        seen: list[tuple[Optional[int], Optional[int]]] = []

        def step(
            s: pa.SensorSample, pred: Optional[pa.Beacon], rear: Optional[pa.Beacon]
        ) -> pa.Control:
            seen.append((pred.step if pred else None, rear.step if rear else None))
            return pa.Control(u=1.0, omega=0.5, omega_dot=0.25)

        e = self.env()
        core = pa.AgentCore(e, pa.agent._FunctionAgent(e, step))
        assert core.pred is not None and core.rear is not None
        core.pred.receive(sent(-1))
        for k in range(10):
            if k < 2:
                core.rear.receive(sent(k - 1))
            core.step(sensor([k, 0.5, 0.0, 0.0, 3.0, 0.0], 3))
        # the predecessor's announcement ages: fresh up to 5 steps (stale_after), then none;
        # the rear neighbour's beacon of step 0, from step 1 on
        self.assertEqual(seen[0], (0, 0))
        self.assertEqual([p for p, _ in seen], [0, 0, 0, 0, 0, None, None, None, None, None])
        self.assertEqual([r for _, r in seen], [0, 0, 0, 0, 0, 0, None, None, None, None])
        self.assertEqual((core.pred_age, core.rear_age), (-1, -1))
        c = core.control
        self.assertEqual((c.step, c.vehicle, c.u, c.omega, c.omega_dot), (9, 3, 1.0, 0.5, 0.25))

    def test_the_default_beacon_errors_are_those_of_the_built_in_followers(self) -> None:
        # a step that returns only its control: the beacon's errors are (3) with the alpha of
        # the built-in followers, here the C3 of the golden drive
        g = golden()
        want = next(f for f in g["followers"] if f["kind"] == "c3")["steps"]
        e = self.env()
        core = pa.AgentCore(e, pa.agent._FunctionAgent(e, lambda s, p, r: pa.Control()))
        assert core.pred is not None and core.rear is not None
        for k, ((s, pred, rear), w) in enumerate(zip(g["drive"], want)):
            p = beacon(pred)
            if p is not None:
                core.pred.receive(p)
            core.rear.receive(beacon(rear))  # type: ignore[arg-type]
            core.step(sensor(s, 3))
            b = core.beacon
            self.assertEqual([b.v, b.e_x, b.e_y, b.e_theta], [w[3], w[5], w[6], w[7]], k)

    def test_the_leader_reports_no_errors_and_records_no_telemetry(self) -> None:
        e = self.env(0)

        class Leader(pa.Agent):
            telemetry: Optional[pa.ObserverTelemetry] = pa.ObserverTelemetry(kappa=1.0)

            def step(
                self, s: pa.SensorSample, p: Optional[pa.Beacon], r: Optional[pa.Beacon]
            ) -> pa.Control:
                return pa.Control(u=0.0, omega=0.1, omega_dot=0.0)

        core = pa.AgentCore(e, Leader(e))
        self.assertIsNone(core.pred)
        s = pa.SensorSample(step=0, vehicle=0, phase=1, v=3.0, omega=0.0)
        core.announce(s)
        b = core.beacon
        self.assertEqual((b.announce, b.v, b.e_x, b.e_y, b.e_theta), (1, 3.0, 0.0, 0.0, 0.0))
        s.phase = 0
        core.step(s)
        self.assertEqual((b.announce, b.e_x, core.rec.has_telemetry), (0, 0.0, 0))
        # the beacon's angular velocity is the command with the keyed odometry noise
        self.assertEqual(b.omega, pa.noise.ReportedOmega(0.02, 1, 0).measure(0.1, 0))
        self.assertNotEqual(b.omega, 0.1)

    def test_a_followers_telemetry_goes_into_the_record(self) -> None:
        e = self.env(2)

        class Follower(pa.Agent):
            def __init__(self, env: pa.Env) -> None:
                super().__init__(env)
                self.telemetry = pa.ObserverTelemetry(kappa=0.5, pred_beacon_age=1)

            def step(
                self, s: pa.SensorSample, p: Optional[pa.Beacon], r: Optional[pa.Beacon]
            ) -> pa.Control:
                return pa.Control()

        agent = Follower(e)
        core = pa.AgentCore(e, agent)
        core.step(sensor([7, 0.5, 0.0, 0.0, 3.0, 0.0], 2))
        t = core.rec.telemetry
        self.assertEqual((core.rec.has_telemetry, t.step, t.vehicle, t.kappa), (1, 7, 2, 0.5))
        agent.telemetry = None
        core.step(sensor([8, 0.5, 0.0, 0.0, 3.0, 0.0], 2))
        self.assertEqual((core.rec.has_telemetry, core.rec.telemetry.kappa), (0, 0.0))


if __name__ == "__main__":
    unittest.main()
