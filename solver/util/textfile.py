"""Input errors and reading a user's text file (a case file, a motion table)."""
from __future__ import annotations

import os


MESSAGE_MAX = 600  # characters of an input error's message; longer ones keep head and tail


class InputError(ValueError):
    """Invalid user input: one line naming the key or the file and what is allowed (never longer
    than MESSAGE_MAX characters: a long middle, a value pasted into it, is cut)."""

    def __init__(self, msg=""):
        msg = str(msg)
        if len(msg) > MESSAGE_MAX:
            msg = msg[:MESSAGE_MAX - 200] + " [...] " + msg[-193:]
        super().__init__(msg)


def excerpt(value, limit=80):
    """repr(value) cut to about ``limit`` characters, built without expanding the whole value
    (a huge or deeply shared structure costs no more than its excerpt)."""
    import reprlib
    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxdict, r.maxtuple, r.maxset = 3, 6, 6, 6, 6
    r.maxstring, r.maxother, r.maxlong = limit, limit, limit
    text = r.repr(value)
    return text if len(text) <= limit + 5 else text[:limit] + "..."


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
