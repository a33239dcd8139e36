"""Parsing of option values that carry units: angles, ranges, domains, poses.

Angles are radians inside the library; degrees only at the edges, where the
user writes the unit (``10deg``, ``0.2rad``).
"""

from __future__ import annotations

import math
import re
from fractions import Fraction
from typing import NamedTuple

from localizer.core.bounds import Domain, OutlierAllowance, RangeErrorModel
from localizer.core.limits import MAX_COORD
from localizer.core.selection import ScanSelection
from localizer.errors import InputError

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_ANGLE_RE = re.compile(rf"^\s*({_NUMBER})\s*(deg|rad|°)?\s*$")


def parse_number(text: str, what: str = "value") -> float:
    """Parse a finite float, with a message that names ``what`` on failure.

    Examples
    --------
    >>> parse_number("0.02")
    0.02
    >>> parse_number("nan", "--eps")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --eps: 'nan' is not a finite number
    """
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(f"{text!r} is not a number", source=what) from None
    if not math.isfinite(value):
        raise InputError(f"{text!r} is not a finite number", source=what)
    return value


def parse_angle(text: str, what: str = "angle", default_unit: str | None = None) -> float:
    """Parse an angle written with its unit, returning radians.

    Parameters
    ----------
    text
        ``"10deg"``, ``"10°"`` or ``"0.2rad"``.
    what
        The option or field name used in error messages.
    default_unit
        ``"deg"`` or ``"rad"`` to accept a bare number; ``None`` to require a unit.

    Examples
    --------
    >>> round(parse_angle("180deg"), 12) == round(math.pi, 12)
    True
    >>> parse_angle("0.5rad")
    0.5
    >>> parse_angle("20", "--beam-width")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --beam-width: '20' needs a unit: write 20deg or 20rad
    """
    match = _ANGLE_RE.match(str(text))
    if not match:
        raise InputError(f"{text!r} is not an angle (write e.g. 10deg or 0.2rad)", source=what)
    value = float(match.group(1))
    unit = match.group(2) or default_unit
    if unit is None:
        raise InputError(
            f"{text!r} needs a unit: write {match.group(1)}deg or {match.group(1)}rad", source=what
        )
    if not math.isfinite(value) or abs(value) > 1e6:
        raise InputError(f"{text!r} is out of range", source=what)
    return math.radians(value) if unit in ("deg", "°") else value


def parse_range_error(text: str, what: str = "--range-error") -> RangeErrorModel:
    """Parse ``2%``, ``0.05`` (metres; ``5cm``, ``50mm``) or ``0.03+1%`` (absolute plus relative).

    Examples
    --------
    >>> parse_range_error("2%")
    RangeErrorModel(absolute=0.0, relative=0.02)
    >>> parse_range_error("0.05")
    RangeErrorModel(absolute=0.05, relative=0.0)
    >>> parse_range_error("0.03+1%")
    RangeErrorModel(absolute=0.03, relative=0.01)
    >>> parse_range_error("0.03m+1%"), parse_range_error("5cm")
    (RangeErrorModel(absolute=0.03, relative=0.01), RangeErrorModel(absolute=0.05, relative=0.0))
    >>> parse_range_error("-2%")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --range-error: '-2%' must not be negative
    """
    absolute = relative = 0.0
    s = str(text).strip().replace(" ", "")
    if not s:
        raise InputError("empty value", source=what)
    # Split on a '+' that ends a term (after a digit, '.', '%' or the unit 'm'), not on
    # the sign of an exponent: 0.03m+1%, 3e-2+1%.
    terms = re.split(r"(?<=[\d.%m])\+", s)
    for term in terms:
        if term.endswith("%"):
            relative += parse_number(term[:-1], what) / 100.0
        else:
            absolute += parse_length(term, what)
    if absolute < 0 or relative < 0:
        raise InputError(f"{text!r} must not be negative", source=what)
    if relative >= 1:
        raise InputError(f"{text!r}: a relative error of 100% or more bounds nothing", source=what)
    return RangeErrorModel(absolute, relative)


# Divisors, not factors: 2cm is 2 / 100, the double nearest 0.02 (2 * 0.01 need not be).
_LENGTH_UNITS = {"mm": 1000.0, "cm": 100.0, "m": 1.0}


def parse_length(text: str, what: str, *, positive: bool = False) -> float:
    """Parse a length in metres; ``m``, ``cm`` and ``mm`` may follow the number.

    Examples
    --------
    >>> parse_length("2cm", "--eps"), parse_length("0.05", "--eps"), parse_length("5 mm", "--eps")
    (0.02, 0.05, 0.005)
    >>> parse_length("2c", "--eps")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --eps: '2c' is not a length (write e.g. 0.02, 0.02m or 2cm)
    """
    s = str(text).strip()
    divisor = 1.0
    for unit, d in _LENGTH_UNITS.items():
        if s.endswith(unit):
            s, divisor = s[: -len(unit)].strip(), d
            break
    try:
        float(s)
    except ValueError:
        raise InputError(f"{text!r} is not a length (write e.g. 0.02, 0.02m or 2cm)", source=what) from None
    value = parse_number(s, what) / divisor
    if positive and value <= 0:
        raise InputError(f"{text!r} must be positive", source=what)
    if value < 0:
        raise InputError(f"{text!r} must not be negative", source=what)
    return value


def parse_positive(text: str, what: str) -> float:
    """Parse a strictly positive finite number (metres, seconds, ...).

    Examples
    --------
    >>> parse_positive("0.02", "--eps")
    0.02
    """
    value = parse_number(str(text).removesuffix("m"), what)
    if value <= 0:
        raise InputError(f"{text!r} must be positive", source=what)
    return value


def _parse_pair(text: str, what: str, angle: bool) -> tuple[float, float]:
    parts = text.split(":")
    if len(parts) != 2:
        raise InputError(f"{text!r} is not a range lo:hi", source=what)
    if angle:
        # A unit written once, on the upper bound, applies to both: 0:360deg.
        unit_match = re.search(r"(deg|rad|°)\s*$", parts[1])
        unit = unit_match.group(1) if unit_match else None
        if unit is None and not re.search(r"(deg|rad|°)\s*$", parts[0]):
            # The documented form writes the unit once, on the upper bound.
            lo_text, hi_text = parts[0].strip(), parts[1].strip()
            raise InputError(
                f"{text!r} needs a unit: write {lo_text}:{hi_text}deg or {lo_text}:{hi_text}rad", source=what
            )
        lo = parse_angle(parts[0], what, default_unit=unit)
        hi = parse_angle(parts[1], what)
    else:
        lo = parse_number(parts[0].removesuffix("m"), what)
        hi = parse_number(parts[1].removesuffix("m"), what)
    if not lo < hi:
        raise InputError(f"{text!r}: lower bound is not below upper bound", source=what)
    if max(abs(lo), abs(hi)) > MAX_COORD:
        raise InputError(f"{text!r} is out of range", source=what)
    return lo, hi


def parse_domain(text: str, what: str = "--domain") -> Domain:
    """Parse ``x0:x1,y0:y1[,t0:t1]``; the heading range needs a unit.

    Examples
    --------
    >>> parse_domain("-0.5:4.5,-0.5:3")
    Domain(x=(-0.5, 4.5), y=(-0.5, 3.0), theta=None)
    >>> d = parse_domain("0:1,0:2,0:90deg"); round(d.theta[1], 6)
    1.570796
    >>> parse_domain("0:6,0:4,0:90")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --domain: '0:90' needs a unit: write 0:90deg or 0:90rad
    >>> parse_domain("1:0,0:1")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --domain: '1:0': lower bound is not below upper bound
    """
    parts = str(text).split(",")
    if len(parts) not in (2, 3):
        raise InputError(f"{text!r} is not x0:x1,y0:y1[,t0:t1]", source=what)
    x = _parse_pair(parts[0], what, angle=False)
    y = _parse_pair(parts[1], what, angle=False)
    theta = _parse_pair(parts[2], what, angle=True) if len(parts) == 3 else None
    if theta is not None and theta[1] - theta[0] > 2 * math.pi + 1e-9:
        raise InputError(f"{parts[2]!r} spans more than a full turn", source=what)
    return Domain(x, y, theta)


class Pose(NamedTuple):
    """A pose written on the command line: metres and radians."""

    x: float
    y: float
    theta: float


def parse_pose(text: str, what: str = "--pose") -> Pose:
    """Parse ``X,Y,THETA``; ``THETA`` is radians unless written with ``deg``.

    A bare heading is radians so that a pose printed by ``localize`` (always
    radians) can be pasted back; a bare heading beyond a full turn is refused
    (``45`` is almost surely meant as ``45deg``).

    Examples
    --------
    >>> parse_pose("1,2,90deg")[2] == math.pi / 2
    True
    >>> parse_pose("1,2")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --pose: '1,2' is not X,Y,THETA
    >>> parse_pose("1.5,1.0,45")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --pose: heading '45' is more than a turn in radians: write 45deg for degrees
    """
    parts = str(text).split(",")
    if len(parts) != 3:
        raise InputError(f"{text!r} is not X,Y,THETA", source=what)
    x = parse_number(parts[0].strip().removesuffix("m"), what)
    y = parse_number(parts[1].strip().removesuffix("m"), what)
    if max(abs(x), abs(y)) > MAX_COORD:
        raise InputError(f"{text!r} is out of range (|x|, |y| at most {MAX_COORD:g} m)", source=what)
    theta = parse_angle(parts[2], what, default_unit="rad")
    if abs(theta) > 2 * math.pi and _ANGLE_RE.match(parts[2]).group(2) is None:  # type: ignore[union-attr]
        # A bare 45 is far more likely 45 degrees than seven turns and a bit.
        bare = parts[2].strip()
        raise InputError(
            f"heading {bare!r} is more than a turn in radians: write {bare}deg for degrees", source=what
        )
    return Pose(x, y, theta)


def parse_count(text: str, what: str, minimum: int = 0) -> int:
    """Parse a non-negative integer count.

    Examples
    --------
    >>> parse_count("16", "--outliers")
    16
    >>> parse_count("1.5", "--outliers")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --outliers: '1.5' is not a whole number
    """
    try:
        value = int(str(text).strip())
    except ValueError:
        raise InputError(f"{text!r} is not a whole number", source=what) from None
    if value < minimum:
        raise InputError(f"{text!r} must be at least {minimum}", source=what)
    return value


def format_range_error(bound: RangeErrorModel) -> str:
    """A range error bound as the option writes it.

    Examples
    --------
    >>> format_range_error(RangeErrorModel(0.0, 0.02)), format_range_error(RangeErrorModel(0.03, 0.01))
    ('2%', '0.03+1%')
    """
    parts = []
    if bound.absolute:
        parts.append(f"{bound.absolute:g}")
    if bound.relative:
        parts.append(f"{bound.relative * 100:g}%")
    return "+".join(parts) or "0"


def format_angle(radians: float) -> str:
    """An angle in degrees, as the options write it.

    Examples
    --------
    >>> format_angle(math.radians(20)), format_angle(0.0)
    ('20deg', '0deg')
    """
    return f"{math.degrees(radians):g}deg"


_HEADING_TERM = re.compile(r"^([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)(deg|rad|°)(/m)?$")


class HeadingBound(NamedTuple):
    """A heading error bound ``absolute + relative·|Δθ| + per_metre·|Δ|`` (radians)."""

    absolute: float
    relative: float
    per_metre: float


def parse_heading_error(text: str, what: str) -> HeadingBound:
    """Parse a heading bound ``2deg+10%`` with an optional ``+0.5deg/m`` term.

    Returns ``(a, b, c)``: ``a`` (rad), ``b`` (share of the rotation), ``c`` (rad per metre).

    Examples
    --------
    >>> a, b, c = parse_heading_error("2deg+10%+1deg/m", "--odometry-error-theta")
    >>> round(math.degrees(a), 9), b, round(math.degrees(c), 9)
    (2.0, 0.1, 1.0)
    >>> parse_heading_error("2+10%", "--odometry-error-theta")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --odometry-error-theta: '2' needs a unit (deg or rad), or % of the rotation
    """
    a = b = c = 0.0
    s = str(text).strip().replace(" ", "")
    if not s:
        raise InputError("empty value", source=what)
    for term in re.split(r"(?<=[\d.%a-z°])\+", s):
        if term.endswith("%"):
            try:
                b += float(term[:-1]) / 100.0
            except ValueError:
                raise InputError(f"{term!r} is not a share (write e.g. 10%)", source=what) from None
            continue
        match = _HEADING_TERM.match(term)
        if not match:
            raise InputError(f"{term!r} needs a unit (deg or rad), or % of the rotation", source=what)
        value = float(match.group(1))
        rad = math.radians(value) if match.group(2) in ("deg", "°") else value
        if match.group(3):
            c += rad
        else:
            a += rad
    if not all(math.isfinite(v) for v in (a, b, c)) or min(a, b, c) < 0:
        raise InputError(f"{text!r} must be non-negative and finite", source=what)
    return HeadingBound(a, b, c)


def parse_allowance(text: str, what: str = "--outliers") -> OutlierAllowance:
    """``N`` readings, or ``P%`` of the readings used, rounded down.

    Examples
    --------
    >>> parse_allowance("3"), parse_allowance("30%").of(24)
    (OutlierAllowance(count=3, share=None), 7)
    >>> parse_allowance("100%")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --outliers: '100%' leaves no reading to trust
    """
    s = str(text).strip()
    if not s.endswith("%"):
        return OutlierAllowance(parse_count(s, what))
    value = parse_number(s[:-1], what)
    if value < 0:
        raise InputError(f"{text!r} must not be negative", source=what)
    if value >= 100:
        raise InputError(f"{text!r} leaves no reading to trust", source=what)
    return OutlierAllowance(share=Fraction(s[:-1].strip()) / 100)


def parse_scan_selection(text: str, what: str = "--scans") -> ScanSelection:
    """``START:STOP[:STEP]``, 0-based, either end may be empty.

    Examples
    --------
    >>> parse_scan_selection("10:20"), parse_scan_selection("::5").indices(12)
    (ScanSelection(start=10, stop=20, step=1), range(0, 12, 5))
    """
    parts = str(text).split(":")
    if len(parts) not in (2, 3):
        raise InputError(f"{text!r} is not START:STOP[:STEP]", what)
    start = parse_count(parts[0], what) if parts[0].strip() else 0
    stop = parse_count(parts[1], what) if parts[1].strip() else None
    step = parse_count(parts[2], what, minimum=1) if len(parts) == 3 and parts[2].strip() else 1
    if stop is not None and stop <= start:
        raise InputError(f"{text!r}: STOP must be greater than START", what)
    return ScanSelection(start, stop, step)
