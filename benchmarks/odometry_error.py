"""Odometry error between laser records of the Radish logs, and bounds that cover it.

For each step (laser record ``k`` to ``k + 1``, about 1 m and 10–20° apart) the
measured increment (last ``ODOM`` before record ``k + 1`` relative to the
odometry at record ``k``) is compared with the corrected increment (between the
SLAM-corrected poses), both in the robot frame at record ``k``
(see ``carmen_odometry.py``). Printed per log:

1. quantiles of the error: forward ``e_x``, lateral ``e_y``, their norm, heading;
   heading per metre travelled and per radian turned, translation per metre
   (ratios over steps that travel at least 0.2 m / turn at least 5°);
   the signed mean shows a bias (e.g. a wheel-scale error);
2. bounds of the form ``|e_x|, |e_y| ≤ a + b·|Δ|`` and
   ``|e_θ| ≤ a + b·|Δθ| + c·|Δ|``, where ``|Δ|`` and ``|Δθ|`` are the *measured*
   translation and turn (what a tracker knows), fitted to cover 95 %, 99 % and
   100 % of the steps of each log and of both together: among the slopes of a
   grid, the one whose smallest covering offset gives the least mean bound over
   the steps;
3. the share of steps each fitted bound, and a few round ones, covers on each
   log: per component and all three at once (a tracker needs all three).

Data: Radish / University of Freiburg corrected CARMEN logs (see ../shared/data/README.md).
The corrected poses are a SLAM estimate (a few cm, about half a degree), not
independent ground truth: part of the "error" is theirs.
Run:  python benchmarks/odometry_error.py [--env aces --env freiburg-101]
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from carmen_odometry import OdometrySteps, read_odometry_steps

from localizer.io.text import read_gzip_text

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "radish"
ENVS = ("aces", "freiburg-101")
QUANTILES = (0.5, 0.9, 0.95, 0.99, 1.0)
TARGETS = (0.95, 0.99, 1.0)
MIN_TRAVEL = 0.2  # m: below it, error per metre is noise over a tiny denominator
MIN_TURN = math.radians(5.0)


@dataclass(frozen=True)
class Bound:
    """``a + b·|Δθ| + c·|Δ|`` (heading) or ``a + c·|Δ|`` (translation, ``b = 0``); radians and metres."""

    a: float
    b: float
    c: float

    def at(self, travel: np.ndarray, turn: np.ndarray) -> np.ndarray:
        return self.a + self.b * turn + self.c * travel


@dataclass(frozen=True)
class Candidate:
    """A bound on each of ``e_x``, ``e_y``, ``e_θ``, with a name."""

    name: str
    x: Bound
    y: Bound
    theta: Bound


def load(env: str) -> OdometrySteps:
    path = DATA / f"{env}-corrected.log.gz"
    return read_odometry_steps(read_gzip_text(str(path)), path.name)


def travel_turn(s: OdometrySteps) -> tuple[np.ndarray, np.ndarray]:
    """Measured ``|Δ|`` (m) and ``|Δθ|`` (rad) of each step."""
    return np.hypot(s.measured[:, 0], s.measured[:, 1]), np.abs(s.measured[:, 2])


def quantile_rows(s: OdometrySteps) -> list[tuple[str, str, np.ndarray, float, int]]:
    """``(label, unit, |values|, signed mean, n)`` for the quantile table."""
    e = s.error
    travel = np.hypot(s.corrected[:, 0], s.corrected[:, 1])
    turn = np.abs(s.corrected[:, 2])
    norm = np.hypot(e[:, 0], e[:, 1])
    moved, turned = travel >= MIN_TRAVEL, turn >= MIN_TURN
    deg = math.degrees(1.0)
    return [
        ("forward e_x", "m", np.abs(e[:, 0]), float(e[:, 0].mean()), len(e)),
        ("lateral e_y", "m", np.abs(e[:, 1]), float(e[:, 1].mean()), len(e)),
        ("position |e_xy|", "m", norm, math.nan, len(e)),
        ("heading e_θ", "deg", np.abs(e[:, 2]) * deg, float(e[:, 2].mean()) * deg, len(e)),
        ("|e_xy| per metre", "%", 100 * norm[moved] / travel[moved], math.nan, int(moved.sum())),
        ("e_θ per metre", "deg/m", np.abs(e[moved, 2]) * deg / travel[moved], math.nan, int(moved.sum())),
        (
            "e_θ per radian turned",
            "%",
            100 * np.abs(e[turned, 2]) / turn[turned],
            math.nan,
            int(turned.sum()),
        ),
    ]


def print_quantiles(env: str, s: OdometrySteps) -> None:
    travel = np.hypot(s.corrected[:, 0], s.corrected[:, 1])
    turn = np.degrees(np.abs(s.corrected[:, 2]))
    print(
        f"\n{env}: {len(s.index)} steps ({s.skipped} without odometry), corrected step "
        f"median {np.median(travel):.2f} m / {np.median(turn):.1f}°, "
        f"max {travel.max():.2f} m / {turn.max():.1f}°"
    )
    head = "".join(f"{'p' + str(round(100 * q)) if q < 1 else 'max':>9}" for q in QUANTILES)
    print(f"  {'error':<24}{'unit':>6}{'n':>5}{'mean±':>9}{head}")
    for label, unit, values, mean, n in quantile_rows(s):
        qs = np.quantile(values, QUANTILES) if len(values) else np.full(len(QUANTILES), math.nan)
        cells = "".join(f"{v:9.3f}" for v in qs)
        m = "" if math.isnan(mean) else f"{mean:+.3f}"
        print(f"  {label:<24}{unit:>6}{n:>5}{m:>9}{cells}")


def _covering_offset(residual: np.ndarray, target: float) -> float:
    """Smallest ``a ≥ 0`` with ``residual ≤ a`` on at least ``target`` of the entries."""
    r = np.sort(residual)
    k = max(math.ceil(target * len(r) - 1e-9), 1) - 1
    return max(float(r[k]), 0.0)


def fit_translation(err: np.ndarray, travel: np.ndarray, target: float) -> Bound:
    """``a + c·|Δ|`` covering ``target`` of ``|err|`` with the least mean bound."""
    best: tuple[float, Bound] | None = None
    for c in np.arange(0.0, 0.5001, 0.0025):
        a = _covering_offset(np.abs(err) - c * travel, target)
        cost = a + c * float(travel.mean())
        if best is None or cost < best[0] - 1e-12:
            best = (cost, Bound(a, 0.0, float(c)))
    assert best is not None
    return best[1]


def fit_heading(err: np.ndarray, travel: np.ndarray, turn: np.ndarray, target: float) -> Bound:
    """``a + b·|Δθ| + c·|Δ|`` covering ``target`` of ``|err|`` with the least mean bound."""
    best: tuple[float, Bound] | None = None
    mean_travel, mean_turn = float(travel.mean()), float(turn.mean())
    for b in np.arange(0.0, 0.5001, 0.005):
        for c in np.arange(0.0, math.radians(15.0) + 1e-9, math.radians(0.1)):
            a = _covering_offset(np.abs(err) - b * turn - c * travel, target)
            cost = a + b * mean_turn + c * mean_travel
            if best is None or cost < best[0] - 1e-12:
                best = (cost, Bound(a, float(b), float(c)))
    assert best is not None
    return best[1]


def fit(name: str, steps: list[OdometrySteps], target: float) -> Candidate:
    e = np.concatenate([s.error for s in steps])
    travel, turn = (np.concatenate(v) for v in zip(*(travel_turn(s) for s in steps), strict=True))
    return Candidate(
        name,
        fit_translation(e[:, 0], travel, target),
        fit_translation(e[:, 1], travel, target),
        fit_heading(e[:, 2], travel, turn, target),
    )


def coverage(c: Candidate, s: OdometrySteps) -> tuple[float, float, float, float]:
    """Share of steps within the bound: ``e_x``, ``e_y``, ``e_θ``, all three."""
    travel, turn = travel_turn(s)
    e = np.abs(s.error)
    ok = [
        e[:, 0] <= c.x.at(travel, turn),
        e[:, 1] <= c.y.at(travel, turn),
        e[:, 2] <= c.theta.at(travel, turn),
    ]
    both = ok[0] & ok[1] & ok[2]
    return tuple(float(v.mean()) for v in (*ok, both))  # type: ignore[return-value]


def describe(c: Candidate) -> str:
    t = c.theta
    return (
        f"x {c.x.a:.3f}+{100 * c.x.c:.1f}%  y {c.y.a:.3f}+{100 * c.y.c:.1f}%  "
        f"θ {math.degrees(t.a):.2f}°+{100 * t.b:.1f}%·|Δθ|+{math.degrees(t.c):.2f}°/m"
    )


def round_candidates() -> list[Candidate]:
    """A few round bounds a user might write by hand."""
    deg = math.radians
    return [
        Candidate(
            "round 5cm+5%, 2°+10%+2°/m",
            Bound(0.05, 0, 0.05),
            Bound(0.05, 0, 0.05),
            Bound(deg(2), 0.1, deg(2)),
        ),
        Candidate(
            "round 10cm+10%, 5°+10%+5°/m", Bound(0.1, 0, 0.1), Bound(0.1, 0, 0.1), Bound(deg(5), 0.1, deg(5))
        ),
        Candidate(
            "round 20cm+10%, 10°+20%+5°/m",
            Bound(0.2, 0, 0.1),
            Bound(0.2, 0, 0.1),
            Bound(deg(10), 0.2, deg(5)),
        ),
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", action="append", choices=ENVS, help="log(s) to read (default: both)")
    args = ap.parse_args(argv)
    envs = args.env or list(ENVS)
    if not DATA.is_dir():
        print(f"data folder {DATA} not found", file=sys.stderr)
        return 2
    steps = {env: load(env) for env in envs}
    print(
        "Odometry error per laser-record step "
        "(measured − corrected increment, robot frame at the step's start)"
    )
    for env, s in steps.items():
        print_quantiles(env, s)

    candidates: list[Candidate] = []
    groups = [(env, [s]) for env, s in steps.items()]
    if len(steps) > 1:
        groups.append(("both", list(steps.values())))
    for label, group in groups:
        for target in TARGETS:
            candidates.append(fit(f"fit {label} {round(100 * target)}%", group, target))
    candidates += round_candidates()

    print("\nBounds |e_x|, |e_y| ≤ a + c·|Δ|; |e_θ| ≤ a + b·|Δθ| + c·|Δ| (measured |Δ|, |Δθ|)")
    width = max(len(c.name) for c in candidates)
    for c in candidates:
        print(f"  {c.name:<{width}}  {describe(c)}")
    print("\nShare of steps covered: e_x / e_y / e_θ / all three")
    print(f"  {'bound':<{width}}" + "".join(f"  {env:>27}" for env in steps))
    for c in candidates:
        cells = "".join(
            "  " + " / ".join(f"{100 * v:5.1f}" for v in coverage(c, s)).rjust(27) for s in steps.values()
        )
        print(f"  {c.name:<{width}}{cells}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
