"""User-given text made safe to print and to use as a folder name."""

from __future__ import annotations

import unicodedata

#: Unicode categories that never reach a terminal raw: control characters (Cc: ESC, CR, BEL,
#: ...), format characters (Cf: bidirectional overrides, zero-width joiners), and separators
#: other than the plain space (Zl, Zp). Raw, they move the cursor or reorder what is shown.
_UNPRINTABLE = ("Cc", "Cf", "Zl", "Zp")

#: A folder name longer than this (in characters) is cut; file systems allow 255 bytes.
MAX_NAME = 100


def _unprintable(c: str) -> bool:
    return unicodedata.category(c) in _UNPRINTABLE


def printable(text) -> str:
    """`text` with every control or format character written as a Python escape (``\\x1b``,
    ``\\u202e``), so that printing it cannot move the cursor, recolour the terminal or reorder
    the line. Used for every user-given string the command line prints."""
    text = str(text)
    if not any(_unprintable(c) for c in text):
        return text
    return "".join(c.encode("unicode_escape").decode("ascii") if _unprintable(c) else c
                   for c in text)


def safe_folder_name(name: str) -> tuple[str, list[str]]:
    """A single path component made from `name` (a scenario's name), and what was changed.

    Path separators ('/' and '\\\\') and control/format characters become '_', '..' becomes
    '_', leading dots and spaces are dropped (no hidden or relative folder), and the result is
    cut to MAX_NAME characters; an empty result is 'unnamed'. Returns (folder name, list of
    the changes in words, empty when the name was used as is).
    """
    changes = []
    if any(c in "/\\" for c in name):
        changes.append("path separators")
    if any(_unprintable(c) for c in name):
        changes.append("control characters")
    out = "".join("_" if c in "/\\" or _unprintable(c) else c for c in name)
    if ".." in out:
        changes.append("'..'")
        while ".." in out:
            out = out.replace("..", "_")
    stripped = out.lstrip(". ").rstrip(" ")
    if stripped != out:
        changes.append("leading dots or spaces")
    out = stripped
    if len(out) > MAX_NAME:
        changes.append(f"more than {MAX_NAME} characters")
        out = out[:MAX_NAME]
    if not out:
        changes.append("nothing left")
        out = "unnamed"
    return out, changes
