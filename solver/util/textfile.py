"""Input errors and reading a user's text file (a case file, a motion table)."""
from __future__ import annotations

import os


class InputError(ValueError):
    """Invalid user input: one line naming the key or the file and what is allowed."""


def read_text_file(path, what, error=InputError):
    """The UTF-8 text of ``path``; ``error`` (one line) for a folder, a missing, unreadable,
    binary or non-UTF-8 file. ``what`` names the file in the message ("case file")."""
    if os.path.isdir(path):
        raise error(f"{what} '{path}': is a folder, expected a file")
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        raise error(f"{what} '{path}': not found") from None
    except OSError as exc:
        raise error(f"{what} '{path}': cannot be read ({exc.strerror})") from None
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise error(f"{what} '{path}': not UTF-8 text (a UTF-16 file); save it as UTF-8")
    if b"\x00" in data:
        raise error(f"{what} '{path}': binary content (NUL bytes), expected a UTF-8 text file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} '{path}': not UTF-8 text (byte {exc.start}); save it as UTF-8") from None
