"""Odometry increments between laser records (benchmarks/carmen_odometry.py)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

from carmen_odometry import read_odometry_steps

from localizer.errors import InputError
from tests.support import paths

DATA = paths.RADISH


def compose(a: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Pose ``a ∘ u``: move by ``u`` (robot frame) from ``a``."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([a[0] + c * u[0] - s * u[1], a[1] + s * u[0] + c * u[1], a[2] + u[2]])


def flaser(pose: np.ndarray, odom: np.ndarray, t: float) -> str:
    p = " ".join(f"{v:.12g}" for v in pose)
    o = " ".join(f"{v:.12g}" for v in odom)
    return f"FLASER 3 1.0 2.0 3.0 {p} {o} {t} host {t}"


def odom(pose: np.ndarray, t: float) -> str:
    return "ODOM " + " ".join(f"{v:.12g}" for v in pose) + f" 0 0 0 {t} host {t}"


def synthetic_log(rng: np.random.Generator, m: int) -> tuple[str, np.ndarray, np.ndarray]:
    """A log of ``m`` laser records; returns it, the corrected poses and the odometry increments."""
    poses = [np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-4, 4)])]
    steps = []
    lines = [odom(rng.normal(size=3), 0.0)]  # before the first record: belongs to no step
    for k in range(m):
        # Raw odometry at the record: anywhere (not reset), so the increment must be taken relative to it.
        at = np.array([rng.uniform(-9, 9), rng.uniform(-9, 9), rng.uniform(-3, 3)])
        lines.append(flaser(poses[k], at, float(k)))
        if k == m - 1:
            break
        u = np.array([rng.uniform(-1.5, 1.5), rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 1.0)])
        for _ in range(rng.integers(0, 3)):  # earlier ODOMs are superseded by the last one
            lines.append(odom(at + rng.normal(size=3), k + 0.5))
        lines.append(odom(compose(at, u), k + 0.9))
        steps.append(u)
        poses.append(
            compose(poses[k], np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3)]))
        )
    return "\n".join(lines) + "\n", np.array(poses), np.array(steps)


@pytest.mark.parametrize("seed", range(5))
def test_increments_match_the_composition(seed: int) -> None:
    rng = np.random.default_rng(seed)
    text, poses, steps = synthetic_log(rng, 12)
    s = read_odometry_steps(text, "t.log")
    assert s.skipped == 0 and s.index.tolist() == list(range(11))
    np.testing.assert_allclose(s.poses, poses, atol=1e-9)
    for k in range(11):
        np.testing.assert_allclose(s.measured[k, :2], steps[k, :2], atol=1e-9)
        assert abs(math.remainder(s.measured[k, 2] - steps[k, 2], 2 * math.pi)) < 1e-9
        # The corrected increment, composed back onto pose k, gives pose k + 1.
        back = compose(poses[k], s.corrected[k])
        np.testing.assert_allclose(back[:2], poses[k + 1, :2], atol=1e-9)
        assert abs(math.remainder(back[2] - poses[k + 1, 2], 2 * math.pi)) < 1e-9
    assert np.all(np.abs(s.error[:, 2]) <= math.pi)


def test_a_step_without_odom_is_skipped() -> None:
    z = np.zeros(3)
    text = "\n".join(
        [
            flaser(z, z, 0),
            flaser(np.array([1.0, 0, 0]), z, 1),
            odom(np.array([0.9, 0, 0]), 1.5),
            flaser(z, z, 2),
        ]
    )
    s = read_odometry_steps(text, "t.log")
    assert s.skipped == 1 and s.index.tolist() == [1]
    np.testing.assert_allclose(s.measured[0], [0.9, 0, 0], atol=1e-12)
    np.testing.assert_allclose(s.corrected[0], [-1, 0, 0], atol=1e-12)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("FLASER 1 2.0 0 0 0 0 0 0 1 h 1\nODOM 1 2 3 0 0 0 1 h\n", "line 2"),
        ("FLASER 1 2.0 0 0 0 0 0 0 1 h 1\nODOM 1 x 3 0 0 0 1 h 1\n", "line 2"),
        ("FLASER 2 2.0 0 0 0 0 0 0 1 h 1\n", "line 1"),
        ("ODOM 1 2 3 0 0 0 1 h 1\n", "no FLASER"),
    ],
)
def test_malformed_records_are_named(text: str, message: str) -> None:
    with pytest.raises(InputError) as err:
        read_odometry_steps(text, "t.log")
    assert message in str(err.value)


@pytest.mark.skipif(not (DATA / "aces-corrected.log.gz").is_file(), reason="Radish data folder absent")
def test_aces_matches_the_data_readme() -> None:
    from localizer.io.text import read_gzip_text

    s = read_odometry_steps(read_gzip_text(str(DATA / "aces-corrected.log.gz")), "aces")
    e = s.error
    pos = np.hypot(e[:, 0], e[:, 1])
    head = np.degrees(np.abs(e[:, 2]))
    # Figures stated in ../shared/data/README.md, to their printed precision.
    assert len(s.index) == 439
    assert abs(np.median(pos) - 0.051) < 0.0015 and abs(np.quantile(pos, 0.99) - 0.21) < 0.015
    assert abs(np.median(head) - 0.72) < 0.015 and abs(np.quantile(head, 0.99) - 10.0) < 0.15
