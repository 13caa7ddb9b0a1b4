#!/usr/bin/env python3
"""The long-platoon candidates' table of docs/studies.md, "Long platoons", measured.

    python3 scripts/long_platoons.py [--platoon target/release/platoon] [--duration 60]

Every candidate on paper-sim (noise, disturbances, the curves of (40)), fused, seed 1: 6
followers for 20 s (Table 2's e_xy MAE), then 16, 32 and 64 followers for `--duration` s
(holds, or the time it diverges at), and the worst mesh ratio of each run that holds. Prints a
Markdown table. Each run is `platoon run --mode fused --no-record --metrics-json - ...`.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CANDIDATES = [
    ("the paper's method (q = 1, eta = 10)", []),
    ("q < lambda: q = 0.5", ["--set", "controller.q=0.5"]),
    ("rear coupling off: q = 0", ["--set", "controller.q=0.0"]),
    ("bounded robust gain: decay_floor = 1", ["--set", "controller.proposed.decay_floor=1.0"]),
    ("leader's speed fed forward (variant leader_speed)", ["--set", "controller.variant=leader_speed"]),
    (
        "leader_speed, q = 0.5",
        ["--set", "controller.variant=leader_speed", "--set", "controller.q=0.5"],
    ),
    (
        "observer eta = eta_bar = 3",
        ["--set", "controller.observer.eta=3.0", "--set", "controller.observer.eta_bar=3.0"],
    ),
    (
        "q = 0, eta = eta_bar = 3",
        [
            "--set",
            "controller.q=0.0",
            "--set",
            "controller.observer.eta=3.0",
            "--set",
            "controller.observer.eta_bar=3.0",
        ],
    ),
    ("scenarios/long-platoon.toml (q = 0.5, eta = eta_bar = 3)", ["scenarios/long-platoon.toml"]),
    (
        "long-platoon.toml, k_theta = 2.5",
        ["scenarios/long-platoon.toml", "--set", "controller.proposed.k_theta=2.5"],
    ),
    (
        "long-platoon.toml, k_theta = 3, k_x = 3",
        [
            "scenarios/long-platoon.toml",
            "--set",
            "controller.proposed.k_theta=3.0",
            "--set",
            "controller.proposed.k_x=3.0",
        ],
    ),
    (
        "scenarios/mesh-stable.toml (long-platoon, k_theta = 3, k_y = 2)",
        ["scenarios/mesh-stable.toml"],
    ),
    ("C3 (reference)", ["--controller", "c3"]),
]


def run(platoon: str, args: list[str], followers: int, duration: float) -> dict:
    cmd = [platoon, "run", "--mode", "fused", "--no-record", "--metrics-json", "-"]
    cmd += ["--followers", str(followers), "--duration", str(duration)] + args
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode not in (0, 1) or not p.stdout.strip():
        sys.exit(f"{' '.join(cmd)}: exit {p.returncode}: {p.stderr[-500:]}")
    return json.loads(p.stdout)


def worst_mesh(d: dict) -> float | None:
    ratios = [
        max(v["mesh_ratio_x"], v["mesh_ratio_y"])
        for v in d["details"]["vehicles"]
        if v.get("mesh_ratio_x") is not None and v.get("mesh_ratio_y") is not None
    ]
    return max(ratios) if ratios else None


def cell(d: dict) -> str:
    if d["diverged"]:
        return f"diverges {d['steps'] * d['dt']:.2f} s"
    m = worst_mesh(d)
    return f"holds, mesh {m:.2f}" if m is not None else "holds"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--platoon", default="target/release/platoon")
    ap.add_argument("--duration", type=float, default=60.0)
    a = ap.parse_args()
    print(
        f"| candidate | 6: e_xy MAE [cm] (mesh) | 16 ({a.duration:g} s) | 32 | 64 |\n"
        "|---|---|---|---|---|"
    )
    for name, args in CANDIDATES:
        six = run(a.platoon, args, 6, 20.0)
        if six["diverged"]:
            first = cell(six)
        else:
            first = f"{six['e_xy_mae_cm']:.2f} ({worst_mesh(six):.2f})"
        rest = [cell(run(a.platoon, args, n, a.duration)) for n in (16, 32, 64)]
        print(f"| {name} | {first} | " + " | ".join(rest) + " |", flush=True)


if __name__ == "__main__":
    main()
