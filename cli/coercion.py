"""Option values converted without a schema library on the common paths.

Typer coerces every parameter's value through a pydantic ``TypeAdapter``,
built when the value is first read; importing pydantic and building the
adapters costs about 0.07 s on each run, a third of a small localization's
whole command. Our options are plain: a string, a flag, a count, or a string
read by the option's own parser (:mod:`localize_cli.options`). Those are
converted here directly; any other value (a malformed number, a list, a type
we do not know) goes to typer's own coercion, built on first use, so every
message and every refusal stays typer's.

If typer's internals change shape, nothing is installed and typer coerces as
usual: slower, never different.
"""

from __future__ import annotations

import re
from typing import Any, Union, get_args, get_origin

#: Decimal integers and floats as a command line writes them; anything else
#: (``1e400``, ``nan``, ``1_000``, ``0x10``) is left to typer, which decides.
_INT = re.compile(r"[+-]?[0-9]+")
_FLOAT = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]{1,3})?")


def _plain(annotation: Any) -> Any:
    """``str``, ``int``, ``float`` or ``bool`` for ``T`` or ``T | None``; else None."""
    if get_origin(annotation) is Union:
        args = [a for a in get_args(annotation) if a is not type(None)]
        annotation = args[0] if len(args) == 1 else None
    return annotation if annotation in (str, int, float, bool) else None


class _PlainRuntimeParam:
    """Converts the plain cases; hands every other value to typer's coercion."""

    def __init__(self, descriptor: Any, build_default: Any):
        self._descriptor = descriptor
        self._build_default = build_default
        self._default: Any = None
        info = descriptor.parameter_info
        self._parser = getattr(info, "parser", None)
        self._type = _plain(descriptor.annotation)
        # Bounds on numbers (and their clamping) are typer's to check.
        if getattr(info, "min", None) is not None or getattr(info, "max", None) is not None:
            self._type = None

    def _fallback(self) -> Any:
        if self._default is None:
            self._default = self._build_default(self._descriptor)
        return self._default

    def coerce(self, value: Any, param: Any, ctx: Any) -> Any:
        if param.multiple or param.nargs != 1:
            return self._fallback().coerce(value, param=param, ctx=ctx)
        if value is None:
            return None
        if self._parser is not None:
            try:
                return self._parser(value)
            except ValueError:  # typer makes that a usage error of its own wording
                return self._fallback().coerce(value, param=param, ctx=ctx)
        kind = self._type
        if kind is not None and type(value) is kind:
            return value
        if isinstance(value, str):
            if kind is str:
                return value
            if kind is int and _INT.fullmatch(value):
                return int(value)
            if kind is float and _FLOAT.fullmatch(value):
                return float(value)
        return self._fallback().coerce(value, param=param, ctx=ctx)


def install(params: Any) -> None:
    """Give each of ``params`` (typer's parameters) the direct conversion."""
    try:
        from typer._coercion import build_runtime_param
    except ImportError:  # another typer: its own coercion, unchanged
        return
    for param in params:
        descriptor = getattr(param, "type_descriptor", None)
        if descriptor is None or getattr(param, "_runtime_param", False) is not None:
            continue
        if getattr(descriptor, "file_annotation", None) is not None:
            continue
        param._runtime_param = _PlainRuntimeParam(descriptor, build_runtime_param)


class PlainCoercion:
    """A mixin for typer's command classes: their parameters, ``--help`` too, converted here."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        install(self.params)  # type: ignore[attr-defined]

    def get_help_option(self, ctx: Any) -> Any:
        option = super().get_help_option(ctx)  # type: ignore[misc]
        if option is not None:
            install([option])
        return option
