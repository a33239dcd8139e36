"""An AMCL-like particle filter on the Radish logs, from a global start: how soon, how right, how steady.

The peer a user would pick against the guaranteed tracker (``pf_filter.py``:
likelihood field on the segment map, AMCL's odometry motion model and
defaults, uniform start over the free cells of the occupancy grid,
low-variance resampling below half the effective size, a fixed number of
particles). Each run starts at a laser record with particles spread over the
whole map, then at each following record applies the logged odometry
increment and weighs by the scan (AMCL would update at each record too: they
are about 1 m apart, beyond its ``update_min_d`` of 0.2 m).

Per run:

- *converged*: the cloud is compact for 5 records in a row: its weighted
  standard deviations (what AMCL's pose covariance reports) are at most 0.5 m
  in ``x`` and ``y`` and 10° in heading, or, with ``--cloud-share Q``, at least
  ``Q`` of the weight lies within 0.5 m and 10° of the weighted mean; steps and
  metres (corrected path) are counted from the start record to the 5th;
- *wrong*: at that record the mean is more than 1 m or 15° from the corrected pose;
- *lost*: after convergence, how many times the mean goes from within to
  beyond 1 m / 15° of the corrected pose, and the share of records within;
- time per record (motion, weighting, resampling; not the evaluation).

Starts: ``ENV:K`` (laser record ``K`` of the log) or ``ENV:sK`` (test scan ``K``
of ``<env>_50scans_index.csv``, e.g. ``aces:s22``, where ACES's symmetry makes
one scan fit several places).

Data: Radish / University of Freiburg corrected CARMEN logs (see ../shared/data/README.md).
Run:  python benchmarks/particle_filter.py [--steps 100] [--seeds 5] [--particles 500 --particles 5000]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from carmen_odometry import read_odometry_steps
from pf_filter import AMCL_ALPHAS, FilterSettings, LikelihoodField, ParticleFilter, summarise
from radish_global import start_record

from localizer.core.angles import wrap_angle
from localizer.io.carmen import read_carmen_log
from localizer.io.rosgrid import classify_cells, parse_ros_map_yaml, read_grid_image
from localizer.io.segments import map_from_segments_csv
from localizer.io.text import read_gzip_text

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "radish"
RANGE_MAX = {"aces": 50.0, "freiburg-101": 81.91}
DEFAULT_STARTS = ("aces:0", "aces:s19", "aces:s22", "freiburg-101:0", "freiburg-101:s25")
COMPACT_RADIUS, COMPACT_ANGLE, COMPACT_RUN = 0.5, math.radians(10.0), 5
WRONG_DIST, WRONG_ANGLE = 1.0, math.radians(15.0)
#: Alphas tuned by hand to the measured odometry error (benchmarks/odometry_error.py): over the logs'
#: steps their rms noise is 1.5–3 times the rms error in translation (0.04–0.06 m) and 2.6–4 times in
#: heading (2.3–2.6°); AMCL's defaults give 7–13 times.
TUNED_ALPHAS = (0.05, 0.005, 0.01, 0.01)


@dataclass
class Environment:
    """What the runs of one log need: scans, increments, corrected poses, field, free cells."""

    name: str
    ranges: list[np.ndarray]
    angles: list[np.ndarray]
    lines: list[int]
    poses: np.ndarray
    increments: np.ndarray  # (m - 1, 3): record k to k + 1, zero where the log has no odometry
    path: np.ndarray  # corrected distance travelled up to each record (m)
    field: LikelihoodField
    free_xy: np.ndarray
    cell: float
    range_max: float


def free_cells(env: str) -> tuple[np.ndarray, float]:
    """Centres of the free cells of the occupancy grid, and the cell size."""
    yaml_path = DATA / f"{env}.yaml"
    info = parse_ros_map_yaml(yaml.safe_load(yaml_path.read_text()), str(yaml_path), DATA)
    pixels, maxval = read_grid_image(info.image, str(info.image))
    _, free = classify_cells(pixels, maxval, info)
    rows, cols = np.nonzero(free)
    h = free.shape[0]
    res = info.resolution
    x = info.origin[0] + (cols + 0.5) * res
    y = info.origin[1] + (h - 1 - rows + 0.5) * res  # image row 0 is the top of the map
    return np.stack([x, y], axis=1), res


def load_environment(env: str) -> Environment:
    log_path = DATA / f"{env}-corrected.log.gz"
    text = read_gzip_text(str(log_path))
    log = read_carmen_log(text, log_path.name)
    steps = read_odometry_steps(text, log_path.name)
    poses = steps.poses
    inc = np.zeros((len(poses) - 1, 3))
    inc[steps.index] = steps.measured
    seg = DATA / f"{env}_segments.csv"
    facets = map_from_segments_csv(seg.read_text(), seg.name).facets
    free_xy, cell = free_cells(env)
    hop = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    return Environment(
        env,
        [r.ranges for r in log.records],
        [r.angles for r in log.records],
        [r.line for r in log.records],
        poses,
        inc,
        np.concatenate([[0.0], np.cumsum(hop)]),
        LikelihoodField.build(facets),
        free_xy,
        cell,
        RANGE_MAX[env],
    )


@dataclass(frozen=True)
class RunResult:
    env: str
    start: str
    particles: int
    alphas: str
    seed: int
    records: int
    converged: bool
    steps: int | None
    metres: float | None
    wrong: bool
    lost: int
    tracked: float | None
    final_ok: bool
    ms_per_step: float


def run(
    env: Environment,
    spec: str,
    settings: FilterSettings,
    alphas_name: str,
    seed: int,
    max_steps: int | None,
    cloud_share: float | None,
) -> RunResult:
    s0 = start_record(env.name, env.lines, spec)
    last = len(env.poses) - 1 if max_steps is None else min(len(env.poses) - 1, s0 + max_steps)
    rng = np.random.default_rng(seed)
    pf = ParticleFilter.uniform(env.free_xy, env.cell, settings, rng)
    compact, bad, elapsed = [], [], 0.0
    for k in range(s0, last + 1):
        t0 = time.perf_counter()
        if k > s0:
            pf.predict(env.increments[k - 1])
        pf.update(env.ranges[k], env.angles[k], env.range_max, env.field)
        t1 = time.perf_counter()
        c = summarise(pf.particles, pf.weights, COMPACT_RADIUS, COMPACT_ANGLE)
        t2 = time.perf_counter()
        pf.maybe_resample()
        elapsed += (t1 - t0) + (time.perf_counter() - t2)
        if cloud_share is None:
            compact.append(max(c.std[0], c.std[1]) <= COMPACT_RADIUS and c.std[2] <= COMPACT_ANGLE)
        else:
            compact.append(c.share_within >= cloud_share)
        err = math.hypot(c.mean[0] - env.poses[k, 0], c.mean[1] - env.poses[k, 1])
        herr = abs(float(wrap_angle(np.array(c.mean[2] - env.poses[k, 2]))))
        bad.append(err > WRONG_DIST or herr > WRONG_ANGLE)
    n = len(compact)
    jc = next((j for j in range(COMPACT_RUN - 1, n) if all(compact[j - COMPACT_RUN + 1 : j + 1])), None)
    common = dict(
        env=env.name,
        start=spec,
        particles=settings.particles,
        alphas=alphas_name,
        seed=seed,
        records=n,
        final_ok=not bad[-1],
        ms_per_step=1e3 * elapsed / n,
    )
    if jc is None:
        return RunResult(
            **common, converged=False, steps=None, metres=None, wrong=False, lost=0, tracked=None
        )
    after = bad[jc:]  # from the record where convergence is declared
    return RunResult(
        **common,
        converged=True,
        steps=jc,
        metres=float(env.path[s0 + jc] - env.path[s0]),
        wrong=after[0],
        lost=sum(1 for j in range(1, len(after)) if after[j] and not after[j - 1]),
        tracked=1.0 - sum(after) / len(after),
    )


def print_runs(results: list[RunResult]) -> None:
    print(
        f"\n{'env':<13}{'start':>6}{'N':>6}{'alphas':>7}{'seed':>5}{'recs':>5}{'conv':>5}{'steps':>6}"
        f"{'metres':>7}{'wrong':>6}{'lost':>5}{'tracked':>8}{'end ok':>7}{'ms/step':>8}"
    )
    for r in results:
        steps = "-" if r.steps is None else str(r.steps)
        metres = "-" if r.metres is None else f"{r.metres:.1f}"
        tracked = "-" if r.tracked is None else f"{100 * r.tracked:.0f}%"
        print(
            f"{r.env:<13}{r.start:>6}{r.particles:>6}{r.alphas:>7}{r.seed:>5}{r.records:>5}"
            f"{'yes' if r.converged else 'no':>5}{steps:>6}{metres:>7}{'yes' if r.wrong else '':>6}"
            f"{r.lost:>5}{tracked:>8}{'yes' if r.final_ok else 'no':>7}{r.ms_per_step:8.2f}"
        )


def print_summary(results: list[RunResult]) -> None:
    keys = list(dict.fromkeys((r.env, r.start, r.particles, r.alphas) for r in results))
    print(
        "\nSummary over seeds: converged (right place / wrong place), median steps and metres to converge "
        "(converged runs), runs that lost the robot later, runs ending on the robot, mean ms per record"
    )
    print(
        f"{'env':<13}{'start':>6}{'N':>6}{'alphas':>7}{'runs':>5}{'conv':>6}{'right':>6}{'wrong':>6}"
        f"{'steps':>7}{'metres':>8}{'lost':>6}{'end ok':>7}{'ms/step':>8}"
    )
    for key in keys:
        rs = [r for r in results if (r.env, r.start, r.particles, r.alphas) == key]
        conv = [r for r in rs if r.converged]
        right = [r for r in conv if not r.wrong]
        steps = f"{statistics.median(r.steps for r in conv):.0f}" if conv else "-"
        metres = f"{statistics.median(r.metres for r in conv):.1f}" if conv else "-"
        lost = sum(1 for r in right if r.lost > 0)
        print(
            f"{key[0]:<13}{key[1]:>6}{key[2]:>6}{key[3]:>7}{len(rs):>5}{len(conv):>6}{len(right):>6}"
            f"{len(conv) - len(right):>6}{steps:>7}{metres:>8}{lost:>6}{sum(r.final_ok for r in rs):>7}"
            f"{statistics.mean(r.ms_per_step for r in rs):8.2f}"
        )


def parse_alphas(text: str) -> tuple[str, tuple[float, float, float, float]]:
    if text == "amcl":
        return "amcl", AMCL_ALPHAS
    if text == "tuned":
        return "tuned", TUNED_ALPHAS
    values = tuple(float(v) for v in text.split(","))
    if len(values) != 4 or min(values) < 0:
        raise argparse.ArgumentTypeError("alphas: 'amcl', 'tuned' or four non-negative numbers a1,a2,a3,a4")
    return text, values  # type: ignore[return-value]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--steps", type=int, default=None, help="records per run after the start (default: to the end)"
    )
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--particles", type=int, action="append", help="particle count(s) (default 2000)")
    ap.add_argument(
        "--alphas",
        type=parse_alphas,
        action="append",
        help="'amcl' (0.2 each, the default), 'tuned' or a1,a2,a3,a4; repeat to compare",
    )
    ap.add_argument("--beams", type=int, default=30, help="beams per scan (AMCL max_beams)")
    ap.add_argument("--combine", choices=("amcl", "product"), default="amcl")
    ap.add_argument("--start", action="append", help=f"ENV:K or ENV:sK (default {' '.join(DEFAULT_STARTS)})")
    ap.add_argument(
        "--cloud-share",
        type=float,
        default=None,
        help="compact: this weight share within 0.5 m / 10° of the mean "
        "(default: standard deviations within 0.5 m / 10°)",
    )
    ap.add_argument("--runs", action="store_true", help="print every run, not only the summary")
    args = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"data folder {DATA} not found", file=sys.stderr)
        return 2
    starts = args.start or list(DEFAULT_STARTS)
    envs: dict[str, Environment] = {}
    results: list[RunResult] = []
    for spec in starts:
        name, _, where = spec.partition(":")
        if name not in RANGE_MAX:
            print(f"unknown environment {name!r} in start {spec!r}", file=sys.stderr)
            return 2
        if name not in envs:
            t0 = time.perf_counter()
            envs[name] = load_environment(name)
            print(
                f"{name}: {len(envs[name].poses)} records, field and free cells in "
                f"{time.perf_counter() - t0:.1f} s",
                file=sys.stderr,
            )
        for n in args.particles or [2000]:
            for alphas_name, alphas in args.alphas or [("amcl", AMCL_ALPHAS)]:
                settings = FilterSettings(
                    particles=n, alphas=alphas, max_beams=args.beams, combine=args.combine
                )
                for seed in range(args.seeds):
                    r = run(
                        envs[name], where or "0", settings, alphas_name, seed, args.steps, args.cloud_share
                    )
                    results.append(r)
                    print(
                        f"  {name}:{where} N={n} {alphas_name} seed {seed}: "
                        f"{'converged' if r.converged else 'not converged'}",
                        file=sys.stderr,
                    )
    criterion = (
        "σ_x, σ_y ≤ 0.5 m and σ_θ ≤ 10°"
        if args.cloud_share is None
        else f"{100 * args.cloud_share:.0f}% of the weight within 0.5 m / 10° of the mean"
    )
    print(
        f"AMCL-like particle filter, likelihood field (σ_hit 0.2 m, z_hit 0.95, z_rand 0.05, "
        f"{args.beams} beams, {args.combine} combination), global uniform start, "
        f"compact = {criterion} for {COMPACT_RUN} records"
    )
    if args.runs:
        print_runs(results)
    print_summary(results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
