"""Reading a file the package was given, the one careful way: a regular file of bounded size, decoded strictly.

Every file a user points the package at (a scenario, model, sweep or waypoint file, a saved
result's tables, a sweep's table) is read through :func:`read_text`: a FIFO or a device would
block or never end, so only a regular file is opened, and no more than its limit is read.  The
text must be UTF-8; a byte-order mark, which spreadsheets write, is dropped.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

BOM = "\ufeff"


def read_bytes(path: str | os.PathLike | Traversable, what: str, limit: int,
               error: Callable[[str], Exception]) -> bytes:
    """At most ``limit`` bytes of the ``what`` file at ``path``; ``error(detail)`` for anything that stops it.

    A path of the user's must be a regular file (not a directory, FIFO or device) of at most
    ``limit`` bytes, checked before it is opened (and the read stops at ``limit`` + 1 bytes in case it grew).
    """
    if isinstance(path, (str, os.PathLike)):
        try:
            info = os.stat(path)
        except FileNotFoundError:
            raise error(f"no such {what} file") from None
        except (OSError, ValueError) as err:  # ValueError: a NUL in the path
            raise error(f"cannot read {what} file: {getattr(err, 'strerror', None) or err}") from None
        if not stat.S_ISREG(info.st_mode):
            kind = "a directory" if stat.S_ISDIR(info.st_mode) else "not a regular file"
            raise error(f"is {kind}; a {what} file must be a regular file")
        if info.st_size > limit:
            raise error(f"is larger than {limit} bytes ({info.st_size}), the most a {what} file may be")
        path = Path(path)
    try:
        with path.open("rb") as file:
            data = file.read(limit + 1)
    except FileNotFoundError:
        raise error(f"no such {what} file") from None
    except OSError as err:
        raise error(f"cannot read {what} file: {err.strerror or err}") from None
    if len(data) > limit:
        raise error(f"is larger than {limit} bytes, the most a {what} file may be")
    return data


def decode(data: bytes, what: str, error: Callable[[str], Exception]) -> str:
    """``data`` as strict UTF-8 text, a leading byte-order mark dropped."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise error(f"cannot read {what} file: not UTF-8 text ({err.reason} at byte {err.start})") from None
    return text[1:] if text.startswith(BOM) else text


def read_text(path: str | os.PathLike | Traversable, what: str, limit: int,
              error: Callable[[str], Exception]) -> str:
    """The text of the ``what`` file at ``path``, read as :func:`read_bytes` and :func:`decode` say."""
    return decode(read_bytes(path, what, limit, error), what, error)
