"""The compressed data blocks of an MDF 4 file, checked before asammdf opens it.

asammdf inflates a ``##DZ`` block whole and trusts the size its header states: a block whose
stream inflates to gigabytes (or to other than it states) costs all memory or fails deep inside
asammdf with a traceback. Here every ``##DZ`` block reachable from the file's header block is
found by following the links of every block (each block: ``##XX`` id, 4 reserved bytes, its
length and its link count as 64-bit integers, then the links), the sizes they state are added up
against the same inflate limit the BLF and gzip readers use, and each is inflated once, bounded,
to check that it holds what it says. A problem is an :class:`InputError` naming the block's offset.
"""

from __future__ import annotations

import mmap
import struct
import zlib
from pathlib import Path

import numpy as np

from mad_data.can.readers.base import Limits
from mad_data.core.errors import InputError

_HEADER = struct.Struct("<4sIQQ")  # id, reserved, block length, link count
#: a DZ block's fixed part: the header, then original block type, zip type, reserved, zip
#: parameter (the column count of a transposed block), original data length, compressed length
_DZ = struct.Struct("<4sIQQ2sBBIQQ")
_ZIP = {0: "deflate", 1: "transposed deflate", 2: "zstd", 3: "transposed zstd", 4: "lz4", 5: "transposed lz4"}
_HD_OFFSET = 64  # the header block follows the 64-byte identification block


def check_zipped_blocks(path: Path, limits: Limits) -> int:
    """The number of bytes the file's DZ blocks inflate to, each checked; an :class:`InputError`
    for a block that states more than the limit allows in all, is corrupt, or inflates to other
    than the size it states."""
    size = path.stat().st_size
    if size < _HD_OFFSET + _HEADER.size:
        return 0
    cap = limits.inflated_cap(size)
    with open(path, "rb") as handle, mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ) as data:
        zipped = _zipped_blocks(data, size)
        total = 0
        for offset in zipped:
            total += _DZ.unpack_from(data, offset)[8]
            if total > cap:
                raise bomb(path, offset, total, limits, size)
        for offset in zipped:
            problem = _check(data, offset, size)
            if problem:
                raise InputError(path, f"compressed (DZ) block: {problem}", field=f"offset {offset}")
    return total


def bomb(path: Path, offset: int, total: int, limits: Limits, size: int) -> InputError:
    """The error of DZ blocks stating more inflated bytes (``total`` up to the one at ``offset``)
    than a file of ``size`` bytes may inflate to."""
    return InputError(
        path,
        f"its compressed (DZ) blocks state {total} inflated bytes up to this one, more "
        f"than {limits.describe_cap(size)}; a decompression bomb? (raise the limit in the [can] "
        "section if the log is real)",
        field=f"offset {offset}",
    )


def _zipped_blocks(data, size: int) -> list[int]:
    """Offsets of the DZ blocks reachable from the header block, in file order. A link to
    something that is not a block is not followed (asammdf reports it, when it matters)."""
    seen: set[int] = set()
    zipped: list[int] = []
    todo = [_HD_OFFSET]
    while todo:
        offset = todo.pop()
        if offset in seen or offset % 8 or offset + _HEADER.size > size:
            continue
        seen.add(offset)
        ident, _, length, links = _HEADER.unpack_from(data, offset)
        if ident[:2] != b"##" or length < _HEADER.size or offset + length > size:
            continue
        if ident == b"##DZ":
            zipped.append(offset)
            continue
        if links > (length - _HEADER.size) // 8:
            continue
        targets = struct.unpack_from(f"<{links}Q", data, offset + _HEADER.size)
        todo.extend(t for t in targets if t and t not in seen)
    return sorted(zipped)


def _check(data, offset: int, size: int) -> str | None:
    """Why the DZ block at ``offset`` is not what it says, or ``None``."""
    if offset + _DZ.size > size:
        return "cut off by the end of the file"
    _, _, length, _, original_type, zip_type, _, param, original, compressed = _DZ.unpack_from(data, offset)
    if zip_type not in _ZIP:
        return f"unknown compression {zip_type} (expected one of {', '.join(f'{k} {v}' for k, v in _ZIP.items())})"
    if _DZ.size + compressed > length:
        return f"states {compressed} compressed bytes, more than its block length {length} holds"
    if zip_type in (1, 3, 5) and param == 0:
        return "a transposed block with 0 columns"
    stream = data[offset + _DZ.size : offset + _DZ.size + compressed]
    name = _ZIP[zip_type]
    try:
        inflated = _inflate(zip_type, stream, original)
    except Exception as exc:  # zlib.error, lz4's RuntimeError: a corrupt stream
        return f"corrupt {name} stream ({type(exc).__name__}: {exc})"
    if inflated is None:
        return None  # a compression this check cannot bound; asammdf's failure is caught later
    if inflated > original:
        return f"inflates to more than the {original} bytes it states"
    if inflated < original:
        return f"inflates to {inflated} bytes, not the {original} it states"
    return None


def _inflate(zip_type: int, stream: bytes, original: int) -> int | None:
    """How many bytes ``stream`` inflates to, reading at most one byte past ``original``."""
    if zip_type in (0, 1):
        inflater = zlib.decompressobj()
        out = len(inflater.decompress(stream, original + 1))
        if out <= original and not inflater.eof:
            out += len(inflater.flush())
            if not inflater.eof:
                raise zlib.error("the stream ends before its end marker")
        return out
    if zip_type in (4, 5):
        from lz4.frame import LZ4FrameDecompressor

        inflater = LZ4FrameDecompressor()
        out = len(inflater.decompress(stream, max_length=original + 1))
        if out <= original and not inflater.eof:
            raise RuntimeError("the stream ends before its end marker")
        return out
    return None


def inflate_block(data, offset: int, size: int) -> bytes:
    """The records a DZ block holds: its stream inflated (never more than the size it states)
    and, for a transposed block, put back in record order. A :class:`ValueError` says why the
    block is not what it says (the same words as :func:`check_zipped_blocks`)."""
    if offset + _DZ.size > size:
        raise ValueError("cut off by the end of the file")
    _, _, length, _, _, zip_type, _, param, original, compressed = _DZ.unpack_from(data, offset)
    if zip_type not in (0, 1):
        raise ValueError(f"compression {zip_type} ({_ZIP.get(zip_type, 'unknown')}) is not read here")
    if _DZ.size + compressed > length or offset + _DZ.size + compressed > size:
        raise ValueError(f"states {compressed} compressed bytes, more than its block length {length} holds")
    if zip_type == 1 and param == 0:
        raise ValueError("a transposed block with 0 columns")
    name = _ZIP[zip_type]
    inflater = zlib.decompressobj()
    try:
        out = inflater.decompress(data[offset + _DZ.size : offset + _DZ.size + compressed], original + 1)
        if len(out) <= original and not inflater.eof:
            out += inflater.flush()
            if not inflater.eof:
                raise zlib.error("the stream ends before its end marker")
    except zlib.error as exc:
        raise ValueError(f"corrupt {name} stream ({type(exc).__name__}: {exc})") from None
    if len(out) > original:
        raise ValueError(f"inflates to more than the {original} bytes it states")
    if len(out) < original:
        raise ValueError(f"inflates to {len(out)} bytes, not the {original} it states")
    if zip_type == 1:  # stored column by column: ``param`` columns of ``lines`` bytes, then a tail
        lines = original // param
        square = lines * param
        matrix = np.frombuffer(out, np.uint8, square).reshape(param, lines)
        out = matrix.T.tobytes() + out[square:]
    return out
