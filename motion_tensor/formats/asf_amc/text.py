"""Acclaim text: the lines of an ASF or AMC file as normalised bytes, and the numbers in them."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ...errors import MocapFormatError

#: A number as the Acclaim files write them.
NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?\Z")
# Bytes the values of an AMC body may consist of (with their separating
# spaces); anything else (letters, '_', ...) sends the file to the precise
# scan, so both paths accept exactly NUMBER's tokens.
NUMBER_BYTES = np.zeros(256, dtype=bool)
NUMBER_BYTES[list(b"0123456789.+-eE ")] = True
_BLANKS_TO_SPACE = bytes.maketrans(b"\t\v\f", b"   ")


def read_lines(path: Path, kind: str) -> list[bytes]:
    """The lines of a text file as bytes, CR/CRLF/LF normalised, tabs and runs of blanks
    collapsed to one space and lines stripped; line ``i`` of the list is file line ``i + 1``."""
    try:
        data = path.read_bytes()
    except OSError as err:
        raise MocapFormatError(f"cannot read the {kind} file: {err.strerror or err}", path) from err
    if not data.strip():
        raise MocapFormatError(f"empty file: expected {kind} text", path, 1)
    nul = data.find(b"\0")
    if nul >= 0:
        before = data[:nul].replace(b"\r\n", b"\n").replace(b"\r", b"\n")
        raise MocapFormatError(f"binary data (a NUL byte): expected {kind} text", path,
                               before.count(b"\n") + 1)
    # Each step runs only when needed: a regex pass over a whole clip costs more than parsing it.
    if b"\r" in data:  # one-byte searches are cheap, replacing is not
        data = data.replace(b"\r\n", b"\n")
        if b"\r" in data:
            data = data.replace(b"\r", b"\n")
    if any(blank in data for blank in (b"\t", b"\v", b"\f")):
        data = data.translate(_BLANKS_TO_SPACE)
    if b"  " in data:
        data = re.sub(rb"  +", b" ", data)
    data = data.replace(b" \n", b"\n").replace(b"\n ", b"\n")
    lines = data.split(b"\n")
    lines[0] = lines[0].lstrip(b" ")
    lines[-1] = lines[-1].rstrip(b" ")
    return lines


def decoded(raw: bytes) -> str:
    """The text of a line's bytes."""
    # Latin-1 maps every byte, so HDM05's raw 0xFC in comments decodes and names round-trip.
    return raw.decode("latin-1")


def finite_number(token: str, path: Path, line: int, what: str) -> float:
    """A finite number of the file (:data:`NUMBER`'s syntax); errors name the line and ``what``."""
    if not NUMBER.match(token):
        raise MocapFormatError(f"expected a number for {what}, found {token!r}", path, line)
    value = float(token)
    if not np.isfinite(value):
        raise MocapFormatError(f"expected a finite number for {what}, found {token!r}", path, line)
    return value
