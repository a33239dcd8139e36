"""Parsing of option values that carry units: angles, ranges, domains, poses.

Angles are radians inside the library; degrees only at the edges, where the
user writes the unit (``10deg``, ``0.2rad``).
"""

from __future__ import annotations

import math
import re

from localizer.core.bounds import Domain, RangeErrorModel
from localizer.core.limits import MAX_COORD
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
    """Parse ``2%``, ``0.05`` (metres) or ``0.03+1%`` (absolute plus relative).

    Examples
    --------
    >>> parse_range_error("2%")
    RangeErrorModel(absolute=0.0, relative=0.02)
    >>> parse_range_error("0.05")
    RangeErrorModel(absolute=0.05, relative=0.0)
    >>> parse_range_error("0.03+1%")
    RangeErrorModel(absolute=0.03, relative=0.01)
    >>> parse_range_error("0.03m+1%")
    RangeErrorModel(absolute=0.03, relative=0.01)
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
            absolute += parse_number(term.removesuffix("m"), what)
    if absolute < 0 or relative < 0:
        raise InputError(f"{text!r} must not be negative", source=what)
    if relative >= 1:
        raise InputError(f"{text!r}: a relative error of 100% or more bounds nothing", source=what)
    return RangeErrorModel(absolute, relative)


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


def parse_pose(text: str, what: str = "--pose") -> tuple[float, float, float]:
    """Parse ``X,Y,THETA``; ``THETA`` is radians unless written with ``deg``.

    A bare heading is radians so that a pose printed by ``localize`` (always
    radians) can be pasted back.

    Examples
    --------
    >>> parse_pose("1,2,90deg")[2] == math.pi / 2
    True
    >>> parse_pose("1,2")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --pose: '1,2' is not X,Y,THETA
    """
    parts = str(text).split(",")
    if len(parts) != 3:
        raise InputError(f"{text!r} is not X,Y,THETA", source=what)
    x = parse_number(parts[0].strip().removesuffix("m"), what)
    y = parse_number(parts[1].strip().removesuffix("m"), what)
    if max(abs(x), abs(y)) > MAX_COORD:
        raise InputError(f"{text!r} is out of range (|x|, |y| at most {MAX_COORD:g} m)", source=what)
    theta = parse_angle(parts[2], what, default_unit="rad")
    return x, y, theta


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
