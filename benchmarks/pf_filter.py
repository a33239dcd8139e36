"""A plain AMCL-like particle filter on a segment map (numpy, vectorised).

What a user would pick to localize a laser robot in a known map (ROS ``amcl``
with its defaults), as a peer for the guaranteed tracker:

- measurement: AMCL's *likelihood field* model. The distance from each beam's
  end point to the nearest wall is read from a field rasterised on a 5 cm grid
  (capped at ``max_dist``, AMCL's ``laser_likelihood_max_dist``, 2 m);
  ``p_z = z_hit·exp(−d²/2σ²) + z_rand/range_max``; max-range readings are
  skipped; ``max_beams`` beams are taken evenly as AMCL does. AMCL combines the
  beams as ``1 + Σ p_z³`` (an ad-hoc product that keeps the filter from
  collapsing on one scan); ``combine="product"`` multiplies them instead;
- motion: AMCL's ``sample_motion_model_odometry`` (differential drive) with its
  ``alpha1..alpha4``;
- start: uniform over the free cells of the occupancy grid (AMCL's global
  localization), heading uniform;
- resampling: low-variance (systematic), when the effective sample size drops
  below half the particles. A fixed number of particles (no KLD adaptation, no
  random-particle injection: AMCL's ``recovery_alpha_*`` are 0 by default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from localizer.core.angles import wrap_angle
from localizer.geometry.distfield import FacetGrid, point_segment_distance

#: ROS amcl defaults (``odom_alpha1..4``).
AMCL_ALPHAS = (0.2, 0.2, 0.2, 0.2)


@dataclass(frozen=True)
class LikelihoodField:
    """Distance to the nearest wall at the points of a grid, capped at ``max_dist`` (also off the grid).

    Attributes
    ----------
    x0, y0
        Position of grid point ``(0, 0)``.
    step
        Grid spacing (m).
    dist
        ``(ny, nx)`` distances.
    max_dist
        The cap (AMCL's ``laser_likelihood_max_dist``).
    """

    x0: float
    y0: float
    step: float
    dist: np.ndarray
    max_dist: float

    @staticmethod
    def build(facets: np.ndarray, step: float = 0.05, max_dist: float = 2.0) -> LikelihoodField:
        """The field over the facets' extent padded by ``max_dist``, exact up to ``max_dist``."""
        f = np.asarray(facets, dtype=float).reshape(-1, 4)
        # Cells of max_dist: the 3 x 3 cells around a point hold every facet within max_dist of it.
        grid = FacetGrid.build(f, max_dist)
        xs = np.arange(f[:, 0::2].min() - max_dist, f[:, 0::2].max() + max_dist + step, step)
        ys = np.arange(f[:, 1::2].min() - max_dist, f[:, 1::2].max() + max_dist + step, step)
        gx, gy = np.meshgrid(xs, ys)
        px, py = gx.ravel(), gy.ravel()
        best = np.full(len(px), max_dist)
        for q, j in grid.neighbourhood(px, py):
            if len(q) == 0:
                continue
            d = point_segment_distance(px[q], py[q], f[j])
            starts = np.flatnonzero(np.concatenate([[True], q[1:] != q[:-1]]))  # q is sorted
            best[q[starts]] = np.minimum(best[q[starts]], np.minimum.reduceat(d, starts))
        return LikelihoodField(float(xs[0]), float(ys[0]), float(step), best.reshape(gx.shape), max_dist)

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The field at the grid points nearest ``(x, y)``; ``max_dist`` off the grid."""
        ny, nx = self.dist.shape
        ix = np.rint((x - self.x0) / self.step).astype(np.int64)
        iy = np.rint((y - self.y0) / self.step).astype(np.int64)
        inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        d = np.full(np.shape(x), self.max_dist)
        d[inside] = self.dist[iy[inside], ix[inside]]
        return d


@dataclass(frozen=True)
class FilterSettings:
    """AMCL's parameters that matter here (its defaults, but ``particles``)."""

    particles: int = 2000
    alphas: tuple[float, float, float, float] = AMCL_ALPHAS
    sigma_hit: float = 0.2
    z_hit: float = 0.95
    z_rand: float = 0.05
    max_beams: int = 30
    combine: str = "amcl"  # "amcl": 1 + Σ p³;  "product": Π p


def subsample(n: int, max_beams: int) -> np.ndarray:
    """AMCL's evenly spaced beam indices.

    Examples
    --------
    >>> subsample(180, 30)[[0, 1, -1]].tolist(), len(subsample(180, 30)), len(subsample(10, 30))
    ([0, 6, 174], 30, 10)
    """
    step = max((n - 1) // max(max_beams - 1, 1), 1)
    return np.arange(0, n, step)[:max_beams]


def sample_motion(
    particles: np.ndarray, increment: np.ndarray, alphas: tuple[float, ...], rng: np.random.Generator
) -> np.ndarray:
    """Move ``(N, 3)`` particles by an odometry increment ``(dx, dy, dθ)`` (robot frame), AMCL's noise."""
    dx, dy, dth = (float(v) for v in increment)
    a1, a2, a3, a4 = alphas
    trans = math.hypot(dx, dy)
    rot1 = math.atan2(dy, dx) if trans >= 0.01 else 0.0  # AMCL: no heading change for a turn in place
    rot2 = float(wrap_angle(np.array(dth - rot1)))

    # AMCL's noise ignores the direction of motion: driving backwards is not a half-turn.
    def _noise(r: float) -> float:
        return min(abs(float(wrap_angle(np.array(r)))), abs(float(wrap_angle(np.array(r - math.pi)))))

    n1, n2 = _noise(rot1), _noise(rot2)
    n = len(particles)
    r1 = rot1 - rng.normal(0.0, math.sqrt(a1 * n1 * n1 + a2 * trans * trans), n)
    t = trans - rng.normal(0.0, math.sqrt(a3 * trans * trans + a4 * n1 * n1 + a4 * n2 * n2), n)
    r2 = rot2 - rng.normal(0.0, math.sqrt(a1 * n2 * n2 + a2 * trans * trans), n)
    out = np.empty_like(particles)
    heading = particles[:, 2] + r1
    out[:, 0] = particles[:, 0] + t * np.cos(heading)
    out[:, 1] = particles[:, 1] + t * np.sin(heading)
    out[:, 2] = wrap_angle(heading + r2)
    return out


def log_likelihood(
    particles: np.ndarray,
    ranges: np.ndarray,
    angles: np.ndarray,
    range_max: float,
    field: LikelihoodField,
    s: FilterSettings,
) -> np.ndarray:
    """Log of the measurement likelihood of each particle (up to a constant)."""
    keep = subsample(len(ranges), s.max_beams)
    r, a = ranges[keep], angles[keep]
    ok = np.isfinite(r) & (r < range_max) & (r > 0)
    r, a = r[ok], a[ok]
    if len(r) == 0:
        return np.zeros(len(particles))
    heading = particles[:, 2:3] + a[None, :]
    ex = particles[:, 0:1] + r[None, :] * np.cos(heading)
    ey = particles[:, 1:2] + r[None, :] * np.sin(heading)
    d = field.distance(ex, ey)
    pz = s.z_hit * np.exp(-(d * d) / (2 * s.sigma_hit**2)) + s.z_rand / range_max
    if s.combine == "product":
        return np.log(pz).sum(axis=1)
    return np.log1p((pz**3).sum(axis=1))


def low_variance_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices drawn by systematic resampling of normalised ``weights``.

    Examples
    --------
    >>> low_variance_resample(np.array([0.0, 0.5, 0.5, 0.0]), np.random.default_rng(0)).tolist()
    [1, 1, 2, 2]
    """
    n = len(weights)
    positions = (rng.uniform() + np.arange(n)) / n
    cumulative = np.cumsum(weights)
    cumulative[-1] = 1.0  # rounding must not leave a position past the end
    return np.searchsorted(cumulative, positions, side="right")


def effective_size(weights: np.ndarray) -> float:
    return float(1.0 / np.sum(weights * weights))


@dataclass(frozen=True)
class CloudSummary:
    """Weighted mean pose of the cloud, its spread, and the weight share within given radii of the mean.

    Attributes
    ----------
    mean
        ``(x, y, θ)``, the heading a circular mean.
    std
        Weighted standard deviations of ``x`` and ``y`` (m) and the circular one of ``θ`` (rad):
        what AMCL's pose covariance reports.
    share_within
        Weight within ``radius`` m and ``angle`` rad of the mean.
    ess
        Effective sample size.
    """

    mean: np.ndarray
    std: np.ndarray
    share_within: float
    ess: float


def summarise(particles: np.ndarray, weights: np.ndarray, radius: float, angle: float) -> CloudSummary:
    """Weighted mean, spread and the weight within ``radius`` m and ``angle`` rad of the mean.

    Examples
    --------
    >>> p = np.array([[0.0, 0, 0.1], [2.0, 0, -0.1], [1.0, 0, 0.0]])
    >>> c = summarise(p, np.array([0.25, 0.25, 0.5]), 0.5, 0.05)
    >>> c.mean.round(6).tolist(), c.std.round(4).tolist(), c.share_within
    ([1.0, 0.0, 0.0], [0.7071, 0.0, 0.0707], 0.5)
    """
    x, y, t = particles[:, 0], particles[:, 1], particles[:, 2]
    mx, my = float(weights @ x), float(weights @ y)
    s, c = float(weights @ np.sin(t)), float(weights @ np.cos(t))
    mt = math.atan2(s, c)
    sx = math.sqrt(max(float(weights @ (x - mx) ** 2), 0.0))
    sy = math.sqrt(max(float(weights @ (y - my) ** 2), 0.0))
    st = math.sqrt(-2.0 * math.log(min(max(math.hypot(s, c), 1e-300), 1.0)))
    near = (np.hypot(x - mx, y - my) <= radius) & (np.abs(wrap_angle(t - mt)) <= angle)
    return CloudSummary(
        np.array([mx, my, mt]), np.array([sx, sy, st]), float(weights[near].sum()), effective_size(weights)
    )


class ParticleFilter:
    """Particles and normalised weights; :meth:`predict`, :meth:`update`, resampling inside update."""

    def __init__(self, particles: np.ndarray, settings: FilterSettings, rng: np.random.Generator) -> None:
        self.particles = particles
        self.weights = np.full(len(particles), 1.0 / len(particles))
        self.settings = settings
        self.rng = rng
        self.resamples = 0

    @staticmethod
    def uniform(free_xy: np.ndarray, cell: float, settings: FilterSettings, rng: np.random.Generator):
        """Particles uniform over free cells (centres ``free_xy``, side ``cell``) and all headings."""
        n = settings.particles
        pick = free_xy[rng.integers(0, len(free_xy), n)]
        p = np.empty((n, 3))
        p[:, :2] = pick + rng.uniform(-cell / 2, cell / 2, (n, 2))
        p[:, 2] = rng.uniform(-math.pi, math.pi, n)
        return ParticleFilter(p, settings, rng)

    def predict(self, increment: np.ndarray) -> None:
        self.particles = sample_motion(self.particles, increment, self.settings.alphas, self.rng)

    def update(
        self, ranges: np.ndarray, angles: np.ndarray, range_max: float, field: LikelihoodField
    ) -> None:
        """Weigh by the scan, normalise; resample when the effective size is below half."""
        ll = log_likelihood(self.particles, ranges, angles, range_max, field, self.settings)
        logw = np.log(np.maximum(self.weights, 1e-300)) + ll
        w = np.exp(logw - logw.max())
        self.weights = w / w.sum()

    def maybe_resample(self) -> None:
        if effective_size(self.weights) < len(self.weights) / 2:
            idx = low_variance_resample(self.weights, self.rng)
            self.particles = self.particles[idx]
            self.weights = np.full(len(idx), 1.0 / len(idx))
            self.resamples += 1
