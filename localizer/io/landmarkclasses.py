"""Landmark classes: landmarks that look alike (reflectors, beacons of one colour).

A map's landmark may carry a ``class``; a bearing row whose ``landmark`` names
a class instead of an id may be explained by any landmark of that class
(METHOD.md §3: a union over the class). This module validates the classes of
a map and finds the rows that need known association.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from localizer.errors import InputError, short


def landmark_class(value: Any, source: str, item: str) -> str:
    """A landmark's ``class``: a non-empty string, stripped.

    Examples
    --------
    >>> landmark_class(" reflector ", "m.yaml", "landmarks[0]")
    'reflector'
    >>> landmark_class("", "m.yaml", "landmarks[1]")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: m.yaml: landmarks[1]: class is empty
    """
    if not isinstance(value, str):
        raise InputError(f"class must be a name (a string), not {short(value)}", source, item)
    text = value.strip()
    if not text:
        raise InputError("class is empty", source, item)
    return text


def check_class_names(ids: Sequence[str], classes: Sequence[str], source: str) -> None:
    """Refuse a class named like a landmark id: a bearing naming it would be ambiguous.

    Raises
    ------
    InputError
        Naming the first landmark whose class is also an id.

    Examples
    --------
    >>> check_class_names(["a", "b"], ["pole", "a"], "m.yaml")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: m.yaml: landmarks[1]: class 'a' is also a landmark id (ambiguous in bearings)
    """
    known = set(ids)
    for k, cls in enumerate(classes):
        if cls and cls in known:
            raise InputError(
                f"class {short(cls)} is also a landmark id (ambiguous in bearings)", source, f"landmarks[{k}]"
            )


def class_counts(classes: Sequence[str]) -> dict[str, int]:
    """How many landmarks each class has, in order of first use (landmarks without a class left out).

    Examples
    --------
    >>> class_counts(["A", "", "B", "A"])
    {'A': 2, 'B': 1}
    """
    out: dict[str, int] = {}
    for cls in classes:
        if cls:
            out[cls] = out.get(cls, 0) + 1
    return out


def first_ambiguous(classes: np.ndarray, mask: np.ndarray) -> tuple[int, int] | None:
    """``(scan, observation)`` of the first row naming a class of several landmarks, or ``None``.

    ``classes`` is the ``(B, N)`` object array of :class:`~localizer.io.bearingsfile.BearingScans`
    (the members of the class a row names, ``None`` for a row naming an id).
    """
    for b in range(len(mask)):
        for j in np.flatnonzero(mask[b]):
            members = classes[b, j]
            if members is not None and len(members) > 1:
                return b, int(j)
    return None
