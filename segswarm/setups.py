"""The setup notation: ``10r×3g`` is 10 robots per group × 3 groups.

A *setup* is a world size: ``r`` robots in each of ``g`` groups (``n = r·g``
robots in all; ``r`` counts robots *per group*, as the paper's "r" does). Every
table, figure, log line and command-line option of segswarm writes it
``{r}r×{g}g``: each number carries its letter, so the name reads the same
whatever order it is written in. Typed inputs accept the ASCII ``10rx3g``, any
order (``3g×10r``) and ``*`` or spaces for the cross.

Results files and checkpoint names store a setup under its *key*,
``"{r}x{g}"`` (robots first, as since version 0.1): the key is an identifier,
not a display, and stays so that earlier result databases load unchanged.

The untagged spellings ``AxB`` are still accepted where a user types a setup,
with a :class:`SetupNotationWarning`: experiment setups (``--setup 5x2``) meant
robots × groups, ``segswarm bench --sizes 8x10`` meant groups × robots.
"""

from __future__ import annotations

import re
import warnings

__all__ = [
    "GROUPS_ROBOTS",
    "ROBOTS_GROUPS",
    "SetupNotationWarning",
    "format_setup",
    "parse_setup",
    "parse_setup_key",
    "setup_key",
]

# Which number comes first in an untagged, old-style ``AxB`` spelling.
ROBOTS_GROUPS = "robots-groups"
GROUPS_ROBOTS = "groups-robots"
_ORDERS = (ROBOTS_GROUPS, GROUPS_ROBOTS)

_CROSS = r"\s*[×xX*]?\s*"
_TAGGED = re.compile(rf"\s*(\d+)\s*([rRgG]){_CROSS}(\d+)\s*([rRgG])\s*")
_UNTAGGED = re.compile(r"\s*(\d+)\s*[×xX*]\s*(\d+)\s*")
_KEY = re.compile(r"\s*(\d+)\s*[xX]\s*(\d+)\s*")


class SetupNotationWarning(DeprecationWarning):
    """An untagged ``AxB`` setup: write ``{r}r×{g}g`` instead."""


def format_setup(robots: int, groups: int) -> str:
    """The display name of a setup: ``format_setup(10, 3) == "10r×3g"``."""
    return f"{robots}r×{groups}g"


def setup_key(robots: int, groups: int) -> str:
    """The stored key of a setup: ``setup_key(10, 3) == "10x3"`` (robots first)."""
    return f"{robots}x{groups}"


def parse_setup_key(key: str) -> tuple[int, int]:
    """(robots per group, groups) of a stored key ``"10x3"``, or of a display name.

    Keys are what results databases and task cards store; no warning is issued.
    """
    m = _KEY.fullmatch(key)
    if m is not None:
        return int(m.group(1)), int(m.group(2))
    return parse_setup(key, legacy_order=None)


def parse_setup(
    text: str, *, legacy_order: str | None = ROBOTS_GROUPS, name: str = "setup"
) -> tuple[int, int]:
    """(robots per group, groups) of a typed setup.

    Args:
        text: ``"10r×3g"``, ``"10rx3g"``, ``"3g×10r"`` ...; or, deprecated, the
            untagged ``"10x3"`` read in ``legacy_order``.
        legacy_order: :data:`ROBOTS_GROUPS` or :data:`GROUPS_ROBOTS`: how an
            untagged spelling is read (with a :class:`SetupNotationWarning`);
            ``None`` refuses it.
        name: What the error calls the value.
    """
    if legacy_order is not None and legacy_order not in _ORDERS:
        raise ValueError(f"legacy_order must be one of {_ORDERS}: got {legacy_order!r}")
    if not isinstance(text, str):
        raise TypeError(f"{name} must be a str like '10r×3g': got {text!r}")
    m = _TAGGED.fullmatch(text)
    if m is not None:
        a, ta, b, tb = int(m.group(1)), m.group(2).lower(), int(m.group(3)), m.group(4)
        tb = tb.lower()
        if ta == tb:
            raise ValueError(
                f"{name} names {ta!r} twice; write robots per group and groups, "
                f"e.g. '10r×3g': got {text!r}"
            )
        robots, groups = (a, b) if ta == "r" else (b, a)
    else:
        m = _UNTAGGED.fullmatch(text) if legacy_order is not None else None
        if m is None:
            raise ValueError(
                f"{name} must be ROBOTSr×GROUPSg (robots per group × groups), "
                f"e.g. '10r×3g' or '10rx3g': got {text!r}"
            )
        a, b = int(m.group(1)), int(m.group(2))
        robots, groups = (a, b) if legacy_order == ROBOTS_GROUPS else (b, a)
        warnings.warn(
            f"the untagged {name} {text.strip()!r} is deprecated, read as "
            f"{format_setup(robots, groups)} ({robots} robots per group × "
            f"{groups} group{'s' if groups != 1 else ''}); write "
            f"{format_setup(robots, groups)!r} "
            f"(or {robots}rx{groups}g)",
            SetupNotationWarning,
            stacklevel=2,
        )
    if robots < 1 or groups < 1:
        raise ValueError(
            f"{name} needs at least 1 robot per group and 1 group: got {text!r}"
        )
    return robots, groups
