#!/usr/bin/env python3
"""Mutation check of the control laws: flips the sign of one term of (22), (28), Gamma of
(13) (and a few more: e-bar-v of (27), the robust term, (24), (39)) at a time, runs the
vehicle-agent unit tests, and records which tests failed. Every mutation must be caught.

    python3 scripts/mutate-laws.py             # all mutations, `cargo test --release -p vehicle-agent --lib`
    python3 scripts/mutate-laws.py --full      # the whole package's tests (slower)
    python3 scripts/mutate-laws.py --only x-   # the mutations whose name starts with x-

Not shipped behaviour: it edits vehicle-agent/src/laws.rs in place, one mutation at a time,
and always puts the original back (also on Ctrl-C). Prints a Markdown table; exit 1 when a
mutation survives (or does not apply / does not compile).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAWS = ROOT / "vehicle-agent" / "src" / "laws.rs"

X_LINE = "let x = -robust_term(g.k_x, g.kbar_x, k.e_bar_x, decay) - lambda * k.phi.x - dx;"
Y_LINE = "let y = -robust_term(g.k_y, g.kbar_y, k.e_bar_y, decay) - lambda * k.phi.y - dy;"
OMEGA = """        let omega = -g.k_theta * se
            - g.kbar_theta * g.kbar_theta * se / (se.abs() * g.kbar_theta + decay)
            - k.phi.theta
            - dth;"""
GAMMA = """        let gamma = [
            lambda * k.v * k.e.e_theta.cos() + lambda * k.phi.x,
            lambda * k.v * k.e.e_theta.sin() + lambda * k.phi.y,
            omega + k.phi.theta,
        ];"""
U_EXPLICIT = "Discretisation::Explicit => -robust_term(k, kbar, e, decay),"
U_IMPLICIT = """            let a = (1.0 + h * k) * kbar;
            let b = (1.0 + h * k) * decay + h * kbar * kbar - m * kbar;"""
SMC_X = "let x = -g.a * (k.e_bar_x / g.a).tanh() - g.a_bar * sat(k.e_bar_x / g.d) - lambda * k.phi.x;"
SMC_OMEGA = "let omega = -k.phi.theta - g.b * e_bar_theta.sin() - g.b_bar * sat(e_bar_theta / g.d);"


def sub(block: str, old: str, new: str) -> tuple[str, str]:
    assert block.count(old) == 1, (block, old)
    return block, block.replace(old, new)


# (name, what the mutation does, (original text, mutated text))
MUTATIONS: list[tuple[str, str, tuple[str, str]]] = [
    # (22), x line
    ("x-k", "(22) X: -k_x e-bar_x -> +", (X_LINE, X_LINE.replace(
        "-robust_term(g.k_x, g.kbar_x, k.e_bar_x, decay)",
        "g.k_x * k.e_bar_x - robust_term(0.0, g.kbar_x, k.e_bar_x, decay)"))),
    ("x-kbar", "(22) X: -kbar_x^2 e/(|e| kbar_x + exp) -> +", (X_LINE, X_LINE.replace(
        "-robust_term(g.k_x, g.kbar_x, k.e_bar_x, decay)",
        "-g.k_x * k.e_bar_x + robust_term(0.0, g.kbar_x, k.e_bar_x, decay)"))),
    ("x-phi", "(22) X: -lambda Phi_x -> +", sub(X_LINE, "- lambda * k.phi.x", "+ lambda * k.phi.x")),
    ("x-dhat", "(22) X: -Delta-hat_x -> +", sub(X_LINE, "- dx;", "+ dx;")),
    # (22), y line
    ("y-k", "(22) Y: -k_y e-bar_y -> +", (Y_LINE, Y_LINE.replace(
        "-robust_term(g.k_y, g.kbar_y, k.e_bar_y, decay)",
        "g.k_y * k.e_bar_y - robust_term(0.0, g.kbar_y, k.e_bar_y, decay)"))),
    ("y-kbar", "(22) Y: -kbar_y^2 e/(|e| kbar_y + exp) -> +", (Y_LINE, Y_LINE.replace(
        "-robust_term(g.k_y, g.kbar_y, k.e_bar_y, decay)",
        "-g.k_y * k.e_bar_y + robust_term(0.0, g.kbar_y, k.e_bar_y, decay)"))),
    ("y-phi", "(22) Y: -lambda Phi_y -> +", sub(Y_LINE, "- lambda * k.phi.y", "+ lambda * k.phi.y")),
    ("y-dhat", "(22) Y: -Delta-hat_y -> +", sub(Y_LINE, "- dy;", "+ dy;")),
    # (28), omega line
    ("omega-k", "(28) omega: -k_theta sin e-bar_theta -> +",
     sub(OMEGA, "let omega = -g.k_theta * se", "let omega = g.k_theta * se")),
    ("omega-kbar", "(28) omega: -kbar_theta^2 sin/(|sin| kbar_theta + exp) -> +",
     sub(OMEGA, "- g.kbar_theta * g.kbar_theta * se", "+ g.kbar_theta * g.kbar_theta * se")),
    ("omega-phi", "(28) omega: -Phi_theta -> +", sub(OMEGA, "- k.phi.theta", "+ k.phi.theta")),
    ("omega-dhat", "(28) omega: -Delta-hat_theta -> +", sub(OMEGA, "- dth;", "+ dth;")),
    # (28), u line, both discretisations
    ("u-explicit-k", "(28) u, explicit: -k_v e-bar_v -> +", sub(
        U_EXPLICIT, "-robust_term(k, kbar, e, decay)", "k * e - robust_term(0.0, kbar, e, decay)")),
    ("u-explicit-kbar", "(28) u, explicit: -kbar_v^2 e/(|e| kbar_v + exp) -> +", sub(
        U_EXPLICIT, "-robust_term(k, kbar, e, decay)", "-k * e + robust_term(0.0, kbar, e, decay)")),
    ("u-implicit-k", "(28) u, implicit: -k_v e+ -> + (1 + h k -> 1 - h k)",
     (U_IMPLICIT, U_IMPLICIT.replace("(1.0 + h * k)", "(1.0 - h * k)"))),
    ("u-implicit-kbar", "(28) u, implicit: -kbar_v^2 e+/(..) -> +",
     sub(U_IMPLICIT, "+ h * kbar * kbar - m * kbar", "- h * kbar * kbar - m * kbar")),
    ("ev-v", "(27) e-bar_v = v - v_pse: v -> -v", sub(
        "let e_v = k.v - v_pse;", "k.v - v_pse", "-k.v - v_pse")),
    ("ev-vpse", "(27) e-bar_v = v - v_pse: -v_pse -> +", sub(
        "let e_v = k.v - v_pse;", "k.v - v_pse", "k.v + v_pse")),
    # Gamma of (13)
    ("gamma-x-v", "(13) Gamma_x: lambda v cos e_theta -> -",
     sub(GAMMA, "            lambda * k.v * k.e.e_theta.cos()", "            -lambda * k.v * k.e.e_theta.cos()")),
    ("gamma-x-phi", "(13) Gamma_x: lambda Phi_x -> -",
     sub(GAMMA, "cos() + lambda * k.phi.x", "cos() - lambda * k.phi.x")),
    ("gamma-y-v", "(13) Gamma_y: lambda v sin e_theta -> -",
     sub(GAMMA, "            lambda * k.v * k.e.e_theta.sin()", "            -lambda * k.v * k.e.e_theta.sin()")),
    ("gamma-y-phi", "(13) Gamma_y: lambda Phi_y -> -",
     sub(GAMMA, "sin() + lambda * k.phi.y", "sin() - lambda * k.phi.y")),
    ("gamma-theta-omega", "(13) Gamma_theta: omega -> -omega",
     sub(GAMMA, "            omega + k.phi.theta,", "            -omega + k.phi.theta,")),
    ("gamma-theta-phi", "(13) Gamma_theta: Phi_theta -> -",
     sub(GAMMA, "            omega + k.phi.theta,", "            omega - k.phi.theta,")),
    # shared pieces
    ("robust-k", "robust term of (22)/(28): k e -> -k e", sub(
        "k * e + kbar * kbar * e / (e.abs() * kbar + decay)", "k * e + kbar", "-k * e + kbar")),
    ("robust-kbar", "robust term of (22)/(28): kbar^2 e/(..) -> -", sub(
        "k * e + kbar * kbar * e / (e.abs() * kbar + decay)", "k * e + kbar", "k * e - kbar")),
    ("pse-y", "(24) v_pse: Y sin e_theta -> -", sub(
        "((x * e_theta.cos() + y * e_theta.sin()) / lambda", "+ y * e_theta.sin()", "- y * e_theta.sin()")),
    # (39), C2
    ("c2-x-tanh", "(39) X: -a tanh(e-bar_x / a) -> +", sub(SMC_X, "let x = -g.a", "let x = g.a")),
    ("c2-x-sat", "(39) X: -a-bar sat(e-bar_x / d) -> +", sub(SMC_X, "- g.a_bar", "+ g.a_bar")),
    ("c2-x-phi", "(39) X: -lambda Phi_x -> +", sub(SMC_X, "- lambda * k.phi.x", "+ lambda * k.phi.x")),
    ("c2-omega-phi", "(39) omega: -Phi_theta -> +", sub(SMC_OMEGA, "-k.phi.theta", "k.phi.theta")),
    ("c2-omega-sin", "(39) omega: -b sin e-bar_theta -> +", sub(SMC_OMEGA, "- g.b * ", "+ g.b * ")),
    ("c2-omega-sat", "(39) omega: -b-bar sat(e-bar_theta / d) -> +", sub(SMC_OMEGA, "- g.b_bar", "+ g.b_bar")),
]


def run_tests(full: bool) -> tuple[bool, bool, list[str]]:
    """(compiled, passed, failing test names)."""
    cmd = ["cargo", "test", "--release", "-p", "vehicle-agent", "--no-fail-fast"]
    if not full:
        cmd.append("--lib")
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    out = p.stdout + p.stderr
    failed = sorted(set(re.findall(r"^test (\S+) \.\.\. FAILED$", out, re.M)))
    compiled = "error[E" not in out and "could not compile" not in out
    return compiled, p.returncode == 0, failed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--full", action="store_true", help="run the whole package's tests")
    ap.add_argument("--only", default="", help="mutation name prefix")
    args = ap.parse_args()
    original = LAWS.read_text()
    survivors = 0
    print("| mutation | what | caught by |")
    print("|---|---|---|")
    try:
        for name, what, (old, new) in MUTATIONS:
            if not name.startswith(args.only):
                continue
            if original.count(old) != 1 or old == new:
                print(f"| {name} | {what} | **does not apply** |", flush=True)
                survivors += 1
                continue
            LAWS.write_text(original.replace(old, new))
            compiled, passed, failed = run_tests(args.full)
            LAWS.write_text(original)
            if not compiled:
                caught = "**does not compile**"
                survivors += 1
            elif passed or not failed:
                caught = "**SURVIVED**"
                survivors += 1
            else:
                caught = ", ".join(f"`{f.split('::')[-1]}`" for f in failed)
            print(f"| {name} | {what} | {caught} |", flush=True)
    finally:
        LAWS.write_text(original)
    print(f"\n{survivors} mutation(s) not caught", flush=True)
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main())
