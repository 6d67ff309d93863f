"""The SSD's XML read by local name (SSP 1.0 and 2.0 differ only by namespace), and the error
every refusal of a file raises."""

import math

from ...errors import PvardError


class SSPError(PvardError, ValueError):
    """The SSP cannot be run as it stands; the message names the element."""


def number(path, where, name, text):
    """The attribute ``name`` of element ``where`` (its text ``text``) as a float, or an SSPError
    naming the file, the element and the attribute."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise SSPError(f"{path}: {where} {name} = {text!r} is not a number") from None
    if not math.isfinite(value):
        raise SSPError(f"{path}: {where} {name} = {text!r} is not a finite number")
    return value


def _local(tag):
    return tag.rsplit("}", 1)[-1]


def _child(element, name):
    return next((c for c in element if _local(c.tag) == name), None)


def _children(element, name):
    return [c for c in element if _local(c.tag) == name]
