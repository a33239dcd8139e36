"""Guaranteed tests of the sector model over boxes of poses (METHOD.md §1.4).

For a box of poses ``[x] × [y] × [θ]``, a beam ``i`` and a facet ``j``:

- :func:`never` proves that for **no** pose of the box does the crown sector of
  radii ``[ρ]`` touch the facet from its reflecting side;
- :func:`always` proves that for **every** pose of the box it does, with a
  witness point of the facet that lies in every pose's sector.

Both work on flat arrays of (box, beam, facet) triples, so that the solver
evaluates only what is still open. Everything is computed in the facet's frame
(abscissa ``u`` along ``A → B``, ordinate ``v`` along the left normal), in
interval arithmetic rounded outwards. A facet is represented by the line
through ``A`` at the float angle ``at`` with length ``L``; the slack ``η`` covers
the difference from the exact segment ``A B`` (far below a micrometre).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localizer.geometry import interval as iv
from localizer.geometry.interval import Interval

# Geometric slack (m) covering float representation of facets and witnesses.
ETA = 1e-9
# Angular slack (rad) covering libm's arccos/arcsin and shifts by the float 2π.
_ANGLE_SLACK = 1e-12


@dataclass(frozen=True)
class FacetTable:
    """Per-facet constants, precomputed once per map.

    Attributes
    ----------
    a, b
        ``(m, 2)`` end points.
    length
        ``(m,)`` lengths ``L``.
    angle
        ``(m,)`` direction angles ``at`` of ``A → B`` (float).
    cos, sin
        Enclosures of ``cos(at)`` and ``sin(at)``.
    """

    a: np.ndarray
    b: np.ndarray
    length: np.ndarray
    angle: np.ndarray
    cos: Interval
    sin: Interval

    @staticmethod
    def from_facets(facets: np.ndarray) -> FacetTable:
        """Build the table from ``(m, 4)`` facets ``ax, ay, bx, by``."""
        f = np.asarray(facets, dtype=float).reshape(-1, 4)
        a, b = f[:, :2], f[:, 2:]
        d = b - a
        angle = np.arctan2(d[:, 1], d[:, 0])
        return FacetTable(
            a=a,
            b=b,
            length=np.hypot(d[:, 0], d[:, 1]),
            angle=angle,
            cos=iv.cos(Interval.point(angle)),
            sin=iv.sin(Interval.point(angle)),
        )


@dataclass(frozen=True)
class BeamTable:
    """Per-beam constants for the beams the solver uses.

    Attributes
    ----------
    mount_r, mount_phi
        Sensor mount in polar form in the robot frame.
    alpha
        Beam direction in the robot frame.
    gamma
        Half-aperture.
    rho_lo, rho_hi
        Radius interval of the crown sector, ``[d - δ, d + δ]`` (``rho_lo ≥ 0``).
    """

    mount_r: np.ndarray
    mount_phi: np.ndarray
    alpha: np.ndarray
    gamma: np.ndarray
    rho_lo: np.ndarray
    rho_hi: np.ndarray

    @staticmethod
    def from_arrays(
        mounts: np.ndarray, alpha: np.ndarray, gamma: np.ndarray, rho_lo: np.ndarray, rho_hi: np.ndarray
    ) -> BeamTable:
        """Build the table; the mount radius is rounded up so that ``[r·cos, r·sin]`` encloses the mount."""
        mounts = np.asarray(mounts, dtype=float).reshape(-1, 2)
        r = np.nextafter(np.hypot(mounts[:, 0], mounts[:, 1]), np.inf)
        r = np.where(np.any(mounts != 0, axis=1), r, 0.0)
        return BeamTable(
            mount_r=r,
            mount_phi=np.arctan2(mounts[:, 1], mounts[:, 0]),
            alpha=np.asarray(alpha, dtype=float),
            gamma=np.asarray(gamma, dtype=float),
            rho_lo=np.maximum(np.asarray(rho_lo, dtype=float), 0.0),
            rho_hi=np.asarray(rho_hi, dtype=float),
        )


@dataclass(frozen=True)
class TripleFrame:
    """Sensor position and beam directions of triples, in each facet's frame.

    Attributes
    ----------
    u, v
        Sensor abscissa and ordinate (``v ≥ 0`` on the reflecting side).
    psi
        Beam directions relative to the facet direction, ``θ + α − at + [−γ, γ]``.
    sin_psi, cos_psi
        Their sine and cosine.
    theta
        Heading interval of the box.
    tx, ty
        World position of the sensor.
    """

    u: Interval
    v: Interval
    psi: Interval
    sin_psi: Interval
    cos_psi: Interval
    theta: Interval
    tx: Interval
    ty: Interval

    def take(self, rows: np.ndarray) -> TripleFrame:
        """The frames of the triples selected by a mask or an index array."""
        return TripleFrame(
            self.u[rows],
            self.v[rows],
            self.psi[rows],
            self.sin_psi[rows],
            self.cos_psi[rows],
            self.theta[rows],
            self.tx[rows],
            self.ty[rows],
        )


def mount_offset(theta: Interval, beams: BeamTable, i: np.ndarray) -> tuple[Interval, Interval] | None:
    """The sensor's offset ``r·(cos, sin)(θ + φm)`` from the robot for beams ``i``; ``None`` if all are at it.

    One trigonometric pass, no dependency between the terms.
    """
    r = beams.mount_r[i]
    if not np.any(r):
        return None
    cos_w, sin_w = iv.cos_sin(theta + Interval.point(beams.mount_phi[i]))
    return cos_w.scale(r), sin_w.scale(r)


def triple_frame(
    boxes: np.ndarray, beams: BeamTable, facets: FacetTable, b: np.ndarray, i: np.ndarray, j: np.ndarray
) -> TripleFrame:
    """Evaluate sensor and beam geometry for triples ``(b, i, j)``.

    ``boxes`` is ``(N, 6)``: ``x_lo, x_hi, y_lo, y_hi, theta_lo, theta_hi``.
    """
    bx = boxes[b]
    x = Interval(bx[:, 0], bx[:, 1])
    y = Interval(bx[:, 2], bx[:, 3])
    theta = Interval(bx[:, 4], bx[:, 5])
    ax, ay = facets.a[j, 0], facets.a[j, 1]
    ct, st = facets.cos[j], facets.sin[j]
    at = Interval.point(facets.angle[j])
    offset = mount_offset(theta, beams, i)
    # Sensors at the robot's origin (a laser, usually): T = (x, y).
    tx, ty = (x, y) if offset is None else (x + offset[0], y + offset[1])
    dx, dy = tx - ax, ty - ay
    u = dx * ct + dy * st
    v = dy * ct - dx * st
    gamma = beams.gamma[i]
    psi = theta + Interval.point(beams.alpha[i]) - at + Interval(-gamma, gamma)
    cos_psi, sin_psi = iv.cos_sin(psi)
    return TripleFrame(u, v, psi, sin_psi, cos_psi, theta, tx, ty)


def never_radius(
    frame: TripleFrame, rho: Interval, length: np.ndarray, two_sided: np.ndarray | bool = False
) -> tuple[np.ndarray, Interval]:
    """Mask of triples for which no pose's sector of radii ``rho`` meets the facet, and the radii that can.

    Parameters
    ----------
    frame
        Geometry of the triples (:func:`triple_frame`).
    rho
        Radius interval per triple (``lo ≥ 0``).
    length
        Facet length per triple.
    two_sided
        Per triple (or for all): the facet counts from both sides (a blocking
        facet of the cone model); otherwise the sensor must be on its reflecting
        side (the sector model's echo).

    Returns
    -------
    never
        ``(K,)`` bool.
    radius
        The part of ``rho`` at which a beam of the box can meet the facet's
        line from the allowed side (``rho`` itself where that is not bounded).
    """
    v, s = frame.v, frame.sin_psi
    two = np.broadcast_to(np.asarray(two_sided, dtype=bool), v.lo.shape)
    out = ~two & (v.hi < -ETA)
    # Seen wholly from the back, a two-sided facet is its mirror image: v → −v, sin ψ → −sin ψ.
    flip = two & (v.hi < 0)
    v = Interval(np.where(flip, -v.hi, v.lo), np.where(flip, -v.lo, v.hi))
    s = Interval(np.where(flip, -s.hi, s.lo), np.where(flip, -s.lo, s.hi))
    # The beam meets the facet's line where v + ρ sin ψ = 0.
    on_line = v + rho * s
    out |= (on_line.lo > ETA) | (on_line.hi < -ETA)
    # Radius at which the line is met, for v ≥ 0 and sin ψ < 0: ρ* = v / (−sin ψ).
    s1 = np.maximum(-s.hi, 0.0)
    s2 = -s.lo
    v_lo = np.maximum(v.lo, 0.0) - ETA
    v_hi = v.hi + ETA
    with np.errstate(divide="ignore", invalid="ignore"):
        hit_lo = np.where(
            s2 > 0, np.nextafter(np.maximum(v_lo, 0.0) / np.where(s2 > 0, s2, 1.0), -np.inf), 0.0
        )
        hit_hi = np.where(s1 > 0, np.nextafter(v_hi / np.where(s1 > 0, s1, 1.0), np.inf), np.inf)
    hit_lo = np.where(np.isfinite(hit_lo), np.maximum(hit_lo, 0.0), 0.0)
    # The bracket holds for the v ≥ 0 part: with the side condition the rest is
    # infeasible anyway; a two-sided facet qualifies only when wholly on one side.
    usable = np.where(two, v.lo >= -ETA, v.hi >= -ETA)
    rho_c = Interval(
        np.where(usable, np.maximum(rho.lo, hit_lo), rho.lo),
        np.where(usable, np.minimum(rho.hi, hit_hi), rho.hi),
    )
    out |= usable & (rho_c.lo > rho_c.hi)
    rho_c = Interval(np.minimum(rho_c.lo, rho_c.hi), rho_c.hi)
    abscissa = frame.u + rho_c * frame.cos_psi
    out |= (abscissa.hi < -ETA) | (abscissa.lo > length + ETA)
    return out, rho_c


def witness_points(
    boxes: np.ndarray,
    beams: BeamTable,
    facets: FacetTable,
    b: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    rho: Interval,
) -> np.ndarray:
    """Candidate witness abscissae ``s ∈ [0, 1]`` on each facet, shape ``(K, 5)``.

    For the box's mid pose: where the central beam meets the facet's line, the
    two points of the line at the middle of ``rho`` (the measured range), and
    where the half-way beams meet it. A choice, not a
    proof: :func:`always` proves or rejects each.
    """
    bx = boxes[b]
    xm, ym, tm = 0.5 * (bx[:, 0] + bx[:, 1]), 0.5 * (bx[:, 2] + bx[:, 3]), 0.5 * (bx[:, 4] + bx[:, 5])
    r, phm = beams.mount_r[i], beams.mount_phi[i]
    tx = xm + r * np.cos(tm + phm)
    ty = ym + r * np.sin(tm + phm)
    at = facets.angle[j]
    ca, sa = np.cos(at), np.sin(at)
    dx, dy = tx - facets.a[j, 0], ty - facets.a[j, 1]
    u0, v0 = dx * ca + dy * sa, dy * ca - dx * sa
    length = facets.length[j]
    out = np.empty((len(b), 5))
    gamma = beams.gamma[i]
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, frac in enumerate((0.0, -0.5, 0.5)):
            psi = tm + beams.alpha[i] - at + frac * gamma
            sp, cp = np.sin(psi), np.cos(psi)
            hit = np.where(sp < -1e-12, -v0 / sp, np.nan)
            out[:, 2 * k if k else 0] = (u0 + hit * cp) / length
        d = rho.mid
        half_chord = np.sqrt(d * d - v0 * v0)
        out[:, 1] = (u0 - half_chord) / length
        out[:, 3] = (u0 + half_chord) / length
    return np.where(np.isfinite(out), np.clip(out, 0.0, 1.0), 0.5)


def always(
    frame: TripleFrame,
    beams: BeamTable,
    facets: FacetTable,
    i: np.ndarray,
    j: np.ndarray,
    rho: Interval,
    witnesses: np.ndarray,
    two_sided: np.ndarray | bool = False,
) -> np.ndarray:
    """Mask of triples for which every pose's sector of radii ``rho`` holds a witness of the facet.

    For one witness ``P`` the proof is: the sensor is on the reflecting side
    (unless ``two_sided``, per triple or for all),
    ``|P − T|`` lies in ``rho`` shrunk by ``η``, and the bearing of ``P`` from
    ``T`` minus ``θ + α`` lies in ``[−γ, γ]`` shrunk by ``η/ρ``, all over the box.
    """
    ok_side = np.asarray(two_sided, dtype=bool) | (frame.v.lo >= ETA)
    result = np.zeros(len(i), dtype=bool)
    alpha = Interval.point(beams.alpha[i])
    gamma = beams.gamma[i]
    rho_in = Interval(rho.lo + 2 * ETA, rho.hi - 2 * ETA)
    a, d = facets.a[j], facets.b[j] - facets.a[j]
    tmx, tmy = frame.tx.mid, frame.ty.mid
    for k in range(witnesses.shape[1]):
        todo = ok_side & ~result
        if not todo.any():
            break
        s = witnesses[:, k]
        px, py = a[:, 0] + s * d[:, 0], a[:, 1] + s * d[:, 1]
        dx, dy = Interval.point(px) - frame.tx, Interval.point(py) - frame.ty
        dist = iv.sqrt(iv.sqr(dx) + iv.sqr(dy))
        ok = dist.within(rho_in)
        # A witness within η of the true facet point moves its bearing by at most η / distance.
        ang_slack = 2 * ETA / np.maximum(dist.lo, ETA)
        phi0 = np.arctan2(py - tmy, px - tmx)
        c0, s0 = iv.cos(Interval.point(phi0)), iv.sin(Interval.point(phi0))
        along = dx * c0 + dy * s0
        across = dy * c0 - dx * s0
        ok &= along.lo > 0
        offset = iv.atan(iv.divide_positive(across, along))
        rel = iv.reduce_angle(Interval.point(phi0) + offset - frame.theta - alpha)
        ok &= (rel.lo >= -gamma + ang_slack) & (rel.hi <= gamma - ang_slack)
        result |= todo & ok
    return result


def contract_xy(
    frame: TripleFrame, beams: BeamTable, facets: FacetTable, i: np.ndarray, j: np.ndarray, rho: Interval
) -> tuple[Interval, Interval]:
    """Positions ``(x, y)`` of the box from which beam ``i`` can meet facet ``j``.

    The sensor must lie where the facet, seen back along the beam, puts it: in
    the facet's frame ``v ∈ −ρ sin ψ`` (``v ≥ 0``) and ``u ∈ [0, L] − ρ cos ψ``.
    The bounding box of that parallelogram, minus the mount offset, intersected
    with the box, encloses every feasible robot position for this pair.

    Returns
    -------
    x, y
        Contracted enclosures per triple (possibly empty, ``lo > hi``).
    """
    ETA_I = Interval(np.full(len(i), -ETA), np.full(len(i), ETA))
    v_need = (rho * -frame.sin_psi).intersect(Interval(np.zeros(len(i)), np.full(len(i), np.inf)))
    v_new = frame.v.intersect(v_need + ETA_I)
    u_need = Interval(np.zeros(len(i)), facets.length[j]) - rho * frame.cos_psi
    u_new = frame.u.intersect(u_need + ETA_I)
    empty = v_new.is_empty() | u_new.is_empty()
    ct, st = facets.cos[j], facets.sin[j]
    # Guard the empty cases so that no NaN reaches the arithmetic.
    v_new = Interval(np.where(empty, 0.0, v_new.lo), np.where(empty, 0.0, v_new.hi))
    u_new = Interval(np.where(empty, 0.0, u_new.lo), np.where(empty, 0.0, u_new.hi))
    tx = u_new * ct - v_new * st + facets.a[j, 0]
    ty = u_new * st + v_new * ct + facets.a[j, 1]
    tx, ty = tx.intersect(frame.tx), ty.intersect(frame.ty)
    offset = mount_offset(frame.theta, beams, i)
    x, y = (tx, ty) if offset is None else (tx - offset[0], ty - offset[1])
    x = Interval(np.where(empty, np.inf, x.lo), np.where(empty, -np.inf, x.hi))
    y = Interval(np.where(empty, np.inf, y.lo), np.where(empty, -np.inf, y.hi))
    return x, y


def ray_directions(frame: TripleFrame, facets: FacetTable, j: np.ndarray, rho: Interval) -> Interval:
    """Directions ``ψ`` (in the facet's frame, within ``frame.psi``) of the rays that can meet facet ``j``.

    The hull, possibly empty (``lo > hi``). In the facet's frame the beam meets
    the facet where ``v + ρ sin ψ = 0`` and ``u + ρ cos ψ ∈ [0, L]``. From the
    reflecting side (``v ≥ 0``), ``sin ψ ≤ 0``: ``ψ ∈ [−π, 0]``, where
    ``ψ = −arccos(cos ψ)`` increases with ``cos ψ``, so ``cos ψ ∈ ([0, L] − u) / ρ``
    bounds ``ψ``, and so does ``|sin ψ| ≥ v_lo / ρ_hi``; the sensor may lie up
    to ``η`` behind the line, which widens ``ψ`` by ``4η/ρ``. Triples whose
    crown starts within a micrometre of the sensor keep the whole ``frame.psi``.
    """
    u, v = frame.u, frame.v
    k = len(j)
    reach = Interval(np.full(k, -ETA), facets.length[j] + ETA) - u
    c = iv.divide_positive(reach, rho)
    empty = (c.lo > 1.0) | (c.hi < -1.0)
    # The sensor may be up to η behind the line: sin ψ ≤ η/ρ, ψ ∈ [−π − ε, ε] with
    # ε ≤ 2η/ρ, where −arccos(cos ψ) is within 2ε of ψ.
    whole = rho.lo < 1e-6
    eps = 4 * ETA / np.where(whole, 1.0, rho.lo) + _ANGLE_SLACK
    p_lo = -np.arccos(np.clip(c.lo, -1.0, 1.0)) - eps
    p_hi = -np.arccos(np.clip(c.hi, -1.0, 1.0)) + eps
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.where(rho.hi > 0, np.maximum(v.lo, 0.0) / rho.hi, 0.0)
    m = np.clip(m * (1 - 2.0**-50), 0.0, 1.0)
    a = np.arcsin(m) - _ANGLE_SLACK
    p_lo = np.maximum(p_lo, -np.pi + a - eps)
    p_hi = np.minimum(p_hi, -a + eps)
    empty |= p_lo > p_hi
    # Bring the feasible directions next to the box's: the hull of its copies
    # shifted by whole turns that meet psi (erring towards more copies).
    psi = frame.psi
    k_lo = np.ceil((psi.lo - p_hi) / iv.TWO_PI - 1e-9)
    k_hi = np.floor((psi.hi - p_lo) / iv.TWO_PI + 1e-9)
    empty |= k_lo > k_hi
    h_lo = np.maximum(psi.lo, p_lo + k_lo * iv.TWO_PI - _ANGLE_SLACK)
    h_hi = np.minimum(psi.hi, p_hi + k_hi * iv.TWO_PI + _ANGLE_SLACK)
    empty |= h_lo > h_hi
    lo = np.where(whole, psi.lo, np.where(empty, np.inf, h_lo))
    hi = np.where(whole, psi.hi, np.where(empty, -np.inf, h_hi))
    return Interval(lo, hi)


def contract_theta(
    frame: TripleFrame,
    beams: BeamTable,
    facets: FacetTable,
    i: np.ndarray,
    j: np.ndarray,
    rho: Interval,
    rays: Interval | None = None,
) -> Interval:
    """Headings of the box at which beam ``i`` can meet facet ``j`` (their hull, possibly empty).

    ``θ = ψ − α + at ∓ γ`` over the ray directions ``ψ`` of :func:`ray_directions`
    (passed as ``rays`` when already computed).

    Examples
    --------
    A sensor 1 m in front of a 2 m facet along the x axis, range 1 m ± 1 cm:
    the beam must point nearly straight down (``|sin ψ| ≥ 0.98``), so of 1.6 rad
    of headings around it less than 0.5 rad remains.

    >>> facets = FacetTable.from_facets(np.array([[-1.0, 0.0, 1.0, 0.0]]))
    >>> beams = BeamTable.from_arrays(np.zeros((1, 2)), np.zeros(1), np.full(1, 0.01),
    ...                               np.array([0.99]), np.array([1.01]))
    >>> box = np.array([[-0.01, 0.01, 0.99, 1.01, -np.pi / 2 - 0.8, -np.pi / 2 + 0.8]])
    >>> idx = np.zeros(1, dtype=np.int64)
    >>> frame = triple_frame(box, beams, facets, idx, idx, idx)
    >>> t = contract_theta(frame, beams, facets, idx, idx, Interval(beams.rho_lo, beams.rho_hi))
    >>> bool(t.lo[0] <= -np.pi / 2 <= t.hi[0]), bool(t.hi[0] - t.lo[0] < 0.5)
    (True, True)
    """
    h = ray_directions(frame, facets, j, rho) if rays is None else rays
    empty = h.lo > h.hi
    gamma = beams.gamma[i]
    shift = Interval.point(facets.angle[j]) - Interval.point(beams.alpha[i])
    theta = Interval(np.where(empty, 0.0, h.lo), np.where(empty, 0.0, h.hi)) + shift + Interval(-gamma, gamma)
    theta = theta.intersect(frame.theta)
    return Interval(np.where(empty, np.inf, theta.lo), np.where(empty, -np.inf, theta.hi))


def pair_discs(
    boxes: np.ndarray, beams: BeamTable, b: np.ndarray, i: np.ndarray, rho_lo: np.ndarray, rho_hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A disc ``(cx, cy, r)`` holding beam ``i``'s sector of radii ``[rho_lo, rho_hi]`` over box ``b``.

    ``|T + ρ e(φ) − c| ≤ r_T + |ρ − ρ_m| + ρ_m |e(φ) − e(φ_m)|``, with ``r_T`` the
    half-diagonal of the sensor's position box and ``|e(φ) − e(φ_m)| ≤ 2 sin(a/2)``
    for a half-width ``a`` of the directions (at most ``π``). The radius is
    rounded up generously for float error; the centre is only a choice.
    """
    bx = boxes[b]
    theta = Interval(bx[:, 4], bx[:, 5])
    tx, ty = Interval(bx[:, 0], bx[:, 1]), Interval(bx[:, 2], bx[:, 3])
    offset = mount_offset(theta, beams, i)
    if offset is not None:
        tx, ty = tx + offset[0], ty + offset[1]
    half = 0.5 * (theta.hi - theta.lo) + beams.gamma[i]
    phi_m = 0.5 * (theta.lo + theta.hi) + beams.alpha[i]
    rho_m = 0.5 * (rho_lo + rho_hi)
    cx = tx.mid + rho_m * np.cos(phi_m)
    cy = ty.mid + rho_m * np.sin(phi_m)
    r_t = 0.5 * np.hypot(tx.hi - tx.lo, ty.hi - ty.lo)
    radius = r_t + 0.5 * (rho_hi - rho_lo) + 2 * rho_m * np.sin(0.5 * np.minimum(half, np.pi))
    return cx, cy, radius * (1 + 1e-12) + ETA
