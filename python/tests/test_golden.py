"""The package and the examples against the numbers of the Rust code, bit for bit
(`golden.json`, written by `vehicle_agent::golden`)."""

from __future__ import annotations

import tomllib
import unittest

import platoon_agent as pa
from platoon_agent import geometry, laws, noise
from platoon_agent.faults import FaultSchedule

from .util import beacon, example, golden, make_env, sensor


class KeyedNoise(unittest.TestCase):
    def test_mix64(self) -> None:
        for z, out in golden()["mix64"]:
            self.assertEqual(noise.mix64(z), out, z)

    def test_keyed_normal(self) -> None:
        for seed, stream, vehicle, index, value in golden()["keyed_normal"]:
            self.assertEqual(noise.keyed_normal(seed, stream, vehicle, index), value)

    def test_reported_omega(self) -> None:
        g = golden()["reported_omega"]
        r = noise.ReportedOmega(g["ratio"], g["seed"], g["vehicle"])
        for omega, step, value in g["cases"]:
            self.assertEqual(r.measure(omega, step), value, step)
        self.assertEqual(noise.ReportedOmega(0.0, 1, 3).measure(0.25, 9), 0.25)


class Geometry(unittest.TestCase):
    def test_wrap_angle(self) -> None:
        for a, out in golden()["wrap_angle"]:
            self.assertEqual(geometry.wrap_angle(a), out, a)

    def test_arc_angle_and_rate(self) -> None:
        for l, kappa, kappa_dot, alpha, rate in golden()["arc_angle"]:
            self.assertEqual(geometry.arc_angle(l, kappa), alpha)
            self.assertEqual(geometry.arc_angle_rate(l, kappa, kappa_dot), rate)

    def test_relative_errors_of_eq_3(self) -> None:
        for x, y, th, l, a, ex, ey, et in golden()["relative_errors"]:
            e = geometry.relative_errors(pa.RelativePose(x, y, th), l, a)
            self.assertEqual(tuple(e), (ex, ey, et))

    def test_phi_of_eq_7(self) -> None:
        for v, w, a, ad, l, ex, ey, et, px, py, pt in golden()["phi"]:
            p = geometry.phi(v, w, a, ad, l, geometry.Errors(ex, ey, et))
            self.assertEqual(tuple(p), (px, py, pt))

    def test_curvature_filter(self) -> None:
        g = golden()["curvature_filter"]
        f = geometry.CurvatureFilter(g["tau"], g["dt"])
        for x, (k, kd) in zip(g["inputs"], g["outputs"]):
            self.assertEqual(f.update(x), (k, kd))

    def test_stop_and_go(self) -> None:
        for has, (x, y, th, l, v, vp, h, a, u, w) in golden()["stop_and_go"]:
            pose = pa.RelativePose(x, y, th) if has else None
            self.assertEqual(laws.stop_and_go(pose, l, v, vp, h, a), (u, w))


class Links(unittest.TestCase):
    def test_v2v_delay_and_loss_as_the_rust_beacon_link_sees_them(self) -> None:
        g = golden()["links"]
        faults = FaultSchedule(tomllib.loads(g["scenario"]))
        w = g["window"]
        to_3 = pa.BeaconLink(2, 3, w, faults)
        to_1 = pa.BeaconLink(2, 1, w, faults)

        def seen(link: pa.BeaconLink, k: int) -> object:
            v = link.visible(k)
            return None if v is None else [v[0].step, v[1]]

        for k in range(100):
            self.assertEqual(seen(to_3, k), g["ages_3"][k], k)
            self.assertEqual(seen(to_1, k), g["ages_1"][k], k)
            b = pa.Beacon(step=k, vehicle=2, v=float(k))
            to_3.receive(b)
            to_1.receive(b)
        for sender, receiver, step, lost in g["lost"]:
            self.assertEqual(faults.beacon_lost(sender, receiver, step), bool(lost))

    def test_the_window_and_staleness_of_the_scenario(self) -> None:
        g = golden()["links"]
        e = make_env(g["scenario"], 3)
        self.assertEqual((e.window, e.stale_steps), (g["link_window"], g["stale"]))
        paper = make_env(golden()["scenario"], 3)
        self.assertEqual((paper.window, paper.stale_steps), (6, 5))


class Followers(unittest.TestCase):
    """`examples/follow.py` and `examples/c3.py` in the package's loop, fed what the Rust
    follower was fed, compute its controls and beacons bit for bit (the drive enters and
    leaves the low-speed mode)."""

    def check(self, kind: str, cls_name: str) -> None:
        g = golden()
        f = next(f for f in g["followers"] if f["kind"] == kind)
        vehicle = 3
        e = make_env(g["scenario"], vehicle)
        agent = getattr(example(cls_name), {"follow": "Follow", "c3": "C3"}[kind])(e)
        core = pa.AgentCore(e, agent)
        drive = g["drive"]
        first = sensor(drive[0][0], vehicle)
        first.phase = 1
        core.announce(first)
        b = core.beacon
        step, veh, announce, rest = f["announce"]
        self.assertEqual([b.step, b.vehicle, b.announce], [step, veh, announce])
        self.assertEqual([b.v, b.omega, b.e_x, b.e_y, b.e_theta], rest)
        assert core.pred is not None and core.rear is not None
        for k, ((s, pred, rear), want) in enumerate(zip(drive, f["steps"])):
            p = beacon(pred)
            if p is not None:
                core.pred.receive(p)
                if k % 50 == 7:
                    core.pred.receive(p)  # a repeat is ignored
            r = beacon(rear)
            assert r is not None
            core.rear.receive(r)
            core.step(sensor(s, vehicle))
            c, b = core.control, core.beacon
            got = [c.u, c.omega, c.omega_dot, b.v, b.omega, b.e_x, b.e_y, b.e_theta]
            self.assertEqual(got, want, f"{kind}, step {k}")
            self.assertEqual((c.step, c.vehicle, b.step, b.vehicle, b.announce), (k, 3, k, 3, 0))

    def test_follow(self) -> None:
        self.check("follow", "follow")

    def test_c3(self) -> None:
        self.check("c3", "c3")


if __name__ == "__main__":
    unittest.main()
