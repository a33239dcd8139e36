"""Outliers and misidentified landmarks: hypotheses from landmark triples.

Every triple of bearings fixes a pose exactly (:func:`localizer.bearings.total.total_pose`).
Each such hypothesis is scored by how many of the other bearings it explains;
the best one names the inliers, the near-optimal solver is run on them, and
the inliers are re-read at the refined pose until they no longer change.

Scoring follows what is known about the noise:

- ``σ`` known (per bearing): MSAC, the cost ``Σ min((e_k/σ_k)², g²)`` with the
  gate ``g = 3``; a bearing is an inlier when ``|e_k| ≤ g σ_k``.
- ``σ`` unknown: least median of squares, the ``h``-th smallest ``|e_k|`` with
  ``h = n − max_outliers`` (or about half the bearings plus two with ``auto``);
  the scale is Rousseeuw & Leroy's ``σ̂ = 1.4826 (1 + 5/(n − 3)) med |e_k|`` and
  inliers are within ``3 σ̂``: on clean simulated scans (10 bearings, 1°) the
  usual 2.5 rejected 2.8 % of the good bearings, 3 rejects 1.3 %, at little
  cost against real outliers (known σ and a 3σ gate: 0.2 %).

At the refined pose the residuals are studentised by the leverage of each
bearing, so that one excluded from the fit is judged against what the pose
can predict, not against the noise alone.

At least four bearings must agree for a hypothesis to say anything: with
four or fewer bearings any three fit exactly, so nothing can be rejected and
the scan is solved as a whole (its χ² test still speaks).
"""

from __future__ import annotations

import itertools

import numpy as np

from localizer.bearings.solve import BatchSolution, BearingSolution, solve_batch
from localizer.bearings.total import triple_poses
from localizer.core.angles import wrap_angle

#: Inlier gate in standard deviations when σ is known.
GATE_SIGMAS = 3.0
#: Inlier gate in robust standard deviations when σ is estimated.
GATE_ROBUST = 3.0
#: Smallest robust σ̂ (rad): noise-free data must not reject rounding errors.
MIN_ROBUST_SIGMA = 1e-6
#: Hypotheses per scan at most (random triples beyond that, with a fixed seed).
MAX_TRIPLES = 2000
#: Elements (scans × triples × bearings) per block of the hypothesis search.
_BLOCK = 2_000_000
_REFINE_ROUNDS = 4


def _triples(n: int) -> np.ndarray:
    """All index triples of ``n`` bearings, or a fixed random subset of :data:`MAX_TRIPLES`."""
    allt = np.array(list(itertools.combinations(range(n), 3)), dtype=int)
    if len(allt) <= MAX_TRIPLES:
        return allt
    pick = np.random.default_rng(n).choice(len(allt), MAX_TRIPLES, replace=False)
    return allt[np.sort(pick)]


def _needed(n: int, max_outliers: int | None) -> int:
    """Bearings that must agree: ``n − max_outliers``, or about half plus two for ``auto``; at least 4."""
    if max_outliers is None:
        return max(4, (n + 4) // 2)
    return max(4, n - max_outliers)


def _predicted_residuals(lm: np.ndarray, beta: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """``(G, T, n)`` residuals of every bearing at each hypothesis ``pose`` ``(G, T, 3)``."""
    dx = lm[:, None, :, 0] - pose[..., 0, None]
    dy = lm[:, None, :, 1] - pose[..., 1, None]
    return wrap_angle(np.arctan2(dy, dx) - pose[..., 2, None] - beta[:, None, :])


def _best_hypothesis(
    lm: np.ndarray, beta: np.ndarray, sigma: np.ndarray, known: np.ndarray, max_outliers: int | None
) -> np.ndarray:
    """Inlier masks ``(G, n)`` of the best triple hypothesis of each scan (all ``n`` bearings valid)."""
    g, n = beta.shape
    trip = _triples(n)
    h = min(_needed(n, max_outliers), n)
    best_cost = np.full(g, np.inf)
    best_res = np.full((g, n), np.pi)
    step = max(1, _BLOCK // (n * len(trip)))
    for lo in range(0, g, step):
        sl = slice(lo, lo + step)
        pose, ok = triple_poses(lm[sl], beta[sl], trip)
        res = np.abs(_predicted_residuals(lm[sl], beta[sl], pose))
        res = np.where(ok[..., None] & np.isfinite(res), res, np.pi)
        # Known σ: MSAC cost. Unknown σ: the h-th smallest residual (LMedS).
        ratio = res / sigma[sl][:, None, :]
        msac = np.minimum(ratio * ratio, GATE_SIGMAS**2).sum(axis=-1)
        support = (ratio <= GATE_SIGMAS).sum(axis=-1)
        msac = np.where(support >= 4, msac, np.inf)
        lmeds = np.partition(res, h - 1, axis=-1)[..., h - 1]
        cost = np.where(known[sl, None], msac, lmeds)
        k = np.argmin(cost, axis=1)
        take = np.arange(len(k))
        best_cost[sl] = cost[take, k]
        best_res[sl] = res[take, k]
    return _classify(best_res, sigma, known, max_outliers, np.isfinite(best_cost))


def _robust_sigma(res: np.ndarray, n: int) -> np.ndarray:
    """Robust σ̂ from the residuals ``(G, n)``: Rousseeuw's LMedS scale ``1.4826 (1 + 5/(n − 3)) med |e|``."""
    med = np.median(res, axis=-1)
    return np.maximum(1.4826 * (1.0 + 5.0 / max(n - 3, 1)) * med, MIN_ROBUST_SIGMA)


def _classify(
    res: np.ndarray,
    sigma: np.ndarray,
    known: np.ndarray,
    max_outliers: int | None,
    found: np.ndarray,
    spread: np.ndarray | None = None,
) -> np.ndarray:
    """Inliers ``(G, n)`` from residual magnitudes; at most ``max_outliers`` rejected.

    ``spread`` (optional, ``(G, n)``) divides each residual's scale further: the
    studentising factor ``√(1 ∓ h_k)`` of a fitted pose.
    """
    n = res.shape[1]
    scale = np.where(known[:, None], sigma * GATE_SIGMAS, GATE_ROBUST * _robust_sigma(res, n)[:, None])
    if spread is not None:
        scale = scale * spread
    ratio = res / scale
    inliers = ratio <= 1.0
    if max_outliers is not None:
        # Keep the n − max_outliers best-fitting bearings however far they are.
        keep = max(n - max_outliers, 0)
        if keep > 0:
            order = np.argsort(ratio, axis=1, kind="stable")
            forced = np.zeros_like(inliers)
            np.put_along_axis(forced, order[:, :keep], True, axis=1)
            inliers |= forced
    # Without consensus (fewer than four agree) nothing is rejected.
    return np.where((found & (inliers.sum(axis=1) >= 4))[:, None], inliers, True)


def _studentising(lm: np.ndarray, sol: BatchSolution, inliers: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """``√(1 − h_k)`` for fitted bearings, ``√(1 + h_k)`` for the others, ``h_k`` the leverage.

    A fitted bearing's residual is shrunk by the fit, an excluded one's is
    inflated by the error of the pose, by ``h_k = J_k Cov J_kᵀ / σ_k²``.
    Where the covariance is unknown the factor is 1.
    """
    pose = sol.poses
    dx = lm[..., 0] - pose[:, None, 0]
    dy = lm[..., 1] - pose[:, None, 1]
    r2 = dx * dx + dy * dy
    j = np.stack([dy / r2, -dx / r2, -np.ones_like(r2)], axis=-1)
    cov = sol.covariances
    # With σ estimated, Cov = σ̂² (JᵀJ)⁻¹: undo σ̂² to get the unit-weight leverage.
    unit = np.where(sol.sigma_estimated, sol.sigma**2, 1.0)
    var = np.einsum("gni,gij,gnj->gn", j, cov, j) / (
        unit[:, None] * np.where(sol.sigma_estimated[:, None], 1.0, sigma**2)
    )
    h = np.maximum(np.nan_to_num(var, nan=0.0), 0.0)
    # A fitted bearing cannot explain more than its own variance; an excluded
    # one may be predicted far worse than it is measured.
    return np.sqrt(np.where(inliers, 1.0 - np.minimum(h, 0.95), 1.0 + h))


def solve_robust_batch(
    landmarks: np.ndarray,
    bearings: np.ndarray,
    mask: np.ndarray | None = None,
    sigmas: np.ndarray | None = None,
    method: str = "shimshoni",
    max_outliers: int | None = None,
    passes: int = 1,
) -> BatchSolution:
    """:func:`localizer.bearings.solve.solve_batch` with outlier rejection.

    Parameters
    ----------
    landmarks, bearings, mask, sigmas, method, passes
        As for :func:`localizer.bearings.solve.solve_batch`.
    max_outliers
        At most this many bearings of a scan may be rejected; ``None`` (``auto``)
        lets the data decide, up to about half.

    Returns
    -------
    BatchSolution
        With ``inliers`` the bearings kept.

    Examples
    --------
    >>> ang = np.arange(8) * np.pi / 4
    >>> lm = 5.0 * np.stack([np.cos(ang), np.sin(ang)], axis=1)[None]
    >>> b = np.arctan2(lm[..., 1] - 1.0, lm[..., 0] - 0.5) - 0.2
    >>> b[0, 3] += 0.7  # one landmark misidentified
    >>> sol = solve_robust_batch(lm, b, sigmas=np.full((1, 8), 0.002))
    >>> sol.poses.round(6).tolist(), sol.inliers[0].tolist()
    ([[0.5, 1.0, 0.2]], [True, True, True, False, True, True, True, True])
    """
    with np.errstate(all="ignore"):  # degenerate hypotheses are expected; their NaNs are handled
        return _solve_robust_batch(landmarks, bearings, mask, sigmas, method, max_outliers, passes)


def _solve_robust_batch(
    landmarks: np.ndarray,
    bearings: np.ndarray,
    mask: np.ndarray | None,
    sigmas: np.ndarray | None,
    method: str,
    max_outliers: int | None,
    passes: int,
) -> BatchSolution:
    lm = np.asarray(landmarks, dtype=float)
    beta = np.asarray(bearings, dtype=float)
    valid = np.isfinite(beta) & np.isfinite(lm).all(axis=-1)
    if mask is not None:
        valid &= np.asarray(mask, dtype=bool)
    sg = (
        np.full(beta.shape, np.nan)
        if sigmas is None
        else np.broadcast_to(np.asarray(sigmas, float), beta.shape)
    )
    has_sigma = np.isfinite(sg) & (sg > 0)
    known = np.all(has_sigma | ~valid, axis=1)
    use = valid.copy()
    counts = valid.sum(axis=1)
    for n in np.unique(counts):
        if n < 5:
            continue
        rows = np.flatnonzero(counts == n)
        # Compress each scan's valid bearings to the first n columns.
        cols = np.argsort(~valid[rows], axis=1, kind="stable")[:, :n]
        lm_g = np.take_along_axis(lm[rows], cols[..., None], axis=1)
        b_g = np.take_along_axis(beta[rows], cols, axis=1)
        s_g = np.where(
            known[rows, None], np.take_along_axis(np.where(has_sigma, sg, 1.0)[rows], cols, axis=1), 1.0
        )
        inl = _best_hypothesis(lm_g, b_g, s_g, known[rows], max_outliers)
        for _ in range(_REFINE_ROUNDS):
            sol = solve_batch(
                lm_g,
                b_g,
                sigmas=np.where(known[rows, None], s_g, np.nan),
                method=method,
                use=inl,
                passes=passes,
            )
            res = np.abs(np.nan_to_num(sol.residuals, nan=np.pi))
            found = np.isfinite(sol.poses).all(axis=1)
            new = _classify(res, s_g, known[rows], max_outliers, found, _studentising(lm_g, sol, inl, s_g))
            if np.array_equal(new, inl):
                break
            inl = new
        back = np.zeros((len(rows), beta.shape[1]), dtype=bool)
        np.put_along_axis(back, cols, inl, axis=1)
        use[rows] = back
    return solve_batch(lm, beta, valid, np.where(has_sigma, sg, np.nan), method, use, passes)


def solve_robust(
    landmarks: np.ndarray,
    bearings: np.ndarray,
    sigmas: np.ndarray | float | None = None,
    method: str = "shimshoni",
    max_outliers: int | None = None,
) -> BearingSolution:
    """One scan with outlier rejection: ``(n, 2)`` landmarks, ``(n,)`` bearings (rad)."""
    lm = np.asarray(landmarks, dtype=float)[None]
    beta = np.asarray(bearings, dtype=float)[None]
    sg = None if sigmas is None else np.broadcast_to(np.asarray(sigmas, dtype=float), beta.shape[1:])[None]
    return solve_robust_batch(lm, beta, sigmas=sg, method=method, max_outliers=max_outliers).scan(0)
