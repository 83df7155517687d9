"""The records of an MDF 4 data group, block by block, straight from its data blocks.

A data group's data link is a DT block (records), a DZ block (a DT deflated, possibly transposed
column by column), a DL list of such blocks (chained by its next link) or an HL block heading a
DL chain. The leaves are listed first (cheap: no data is read), their stated inflated sizes added
up against the inflate limit, then each is read once: at most one block's records (and the
record cut at its end) are in memory at a time.

A sorted data group holds one channel group's records back to back. An unsorted one prefixes
each record with its channel group's record id; records of different sizes interleave, so finding
them is a sequential scan, done with numpy by :mod:`.mf4_split`, a few megabytes of a block at a
time. Every record on the way must have a known id, or the block is corrupt.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator

import numpy as np

from mad_data.can.readers import mf4_split
from mad_data.can.readers.mf4_blocks import _DZ, inflate_block
from mad_data.can.readers.mf4_layout import Blocks, Corrupt, DataGroup, Field, Unsupported

_DL_DATA = struct.Struct("<B3xI")  # flags, reserved, count
_HL_DATA = struct.Struct("<HB")  # flags, zip type
#: records handed on at once from one (large, uncompressed) DT block
PIECE_RECORDS = 262_144

#: bytes of an unsorted block split at once (bounds the splitter's own arrays)
SPLIT_BYTES = 1 << 22


def leaves(blocks: Blocks, offset: int) -> list[tuple[int, bytes]]:
    """``(offset, id)`` of every DT or DZ block of a data group's data, in order."""
    if not offset:
        return []
    out: list[tuple[int, bytes]] = []
    ident, _, links, start = blocks.header(offset, (b"##DT", b"##DZ", b"##DL", b"##HL", b"##DV", b"##DI"))
    if ident in (b"##DV", b"##DI"):
        raise Unsupported("column-oriented data (DV/DI blocks)")
    if ident == b"##HL":
        _, zip_type = _HL_DATA.unpack_from(blocks.data, start)
        if zip_type not in (0, 1):
            raise Unsupported(f"compression {zip_type}")
        offset, ident = links[0], b"##DL"
        if not offset:
            return []
    if ident != b"##DL":
        return [(offset, _leaf(blocks, offset, ident))]
    for at, links, start in blocks.chain(offset, b"##DL", "data list"):
        _, count = _DL_DATA.unpack_from(blocks.data, start)
        if count != len(links) - 1:
            raise Corrupt(at, f"a data list of {count} blocks with {len(links) - 1} links to them")
        for link in links[1:]:
            if link:
                ident = blocks.header(link, (b"##DT", b"##DZ", b"##DV", b"##DI"))[0]
                out.append((link, _leaf(blocks, link, ident)))
    return out


def _leaf(blocks: Blocks, offset: int, ident: bytes) -> bytes:
    if ident in (b"##DV", b"##DI"):
        raise Unsupported("column-oriented data (DV/DI blocks)")
    if ident == b"##DZ":
        original_type, zip_type = _DZ.unpack_from(blocks.data, offset)[4:6]
        if original_type != b"DT":
            raise Unsupported(f"a DZ block of {original_type!r} data")
        if zip_type not in (0, 1):
            raise Unsupported(f"compression {zip_type}")
    return ident


def stated_inflated(blocks: Blocks, found: list[tuple[int, bytes]]) -> Iterator[tuple[int, int]]:
    """``(offset, inflated bytes it states)`` of each DZ block."""
    for offset, ident in found:
        if ident == b"##DZ":
            yield offset, _DZ.unpack_from(blocks.data, offset)[8]


def block_bytes(blocks: Blocks, offset: int, ident: bytes, length_to: int | None = None):
    """The records a leaf block holds (a view of the map for a DT block). ``length_to``: where
    a DT block whose length was never written (an unfinished file's last) really ends."""
    if ident == b"##DT":
        length = struct.unpack_from("<Q", blocks.data, offset + 8)[0] if length_to is None else length_to - offset
        return memoryview(blocks.data)[offset + 24 : offset + length]
    try:
        return inflate_block(blocks.data, offset, blocks.size)
    except ValueError as exc:
        raise Corrupt(offset, f"compressed (DZ) block: {exc}") from None


def records(group: DataGroup, pieces: Iterator[tuple[int, bytes | memoryview]]) -> Iterator[dict[int, np.ndarray]]:
    """Per piece of data: ``{record id: (n, size) uint8 records}`` of the CAN groups (the record
    ids stripped), records cut by a block's end completed by the next block."""
    if group.id_size:
        yield from _unsorted(group, pieces)
        return
    carry = b""
    for offset, piece in pieces:
        size = group.groups[0].record_bytes
        if not size:
            raise Corrupt(offset, "records of 0 bytes")
        start = 0
        if carry:
            need = size - len(carry)
            head = carry + bytes(piece[:need])
            if len(head) < size:
                carry = head
                continue
            yield {group.groups[0].record_id: np.frombuffer(head, np.uint8).reshape(1, size)}
            start = need
        whole = (len(piece) - start) // size
        for first in range(0, whole, PIECE_RECORDS):
            n = min(PIECE_RECORDS, whole - first)
            at = start + first * size
            yield {group.groups[0].record_id: np.frombuffer(piece, np.uint8, n * size, at).reshape(n, size)}
        carry = bytes(piece[start + whole * size :])


def _unsorted(group: DataGroup, pieces: Iterator[tuple[int, bytes | memoryview]]) -> Iterator[dict[int, np.ndarray]]:
    """The records of an unsorted data group, :data:`SPLIT_BYTES` of a block at a time; a record
    cut by a block's end is completed from the next block."""
    wanted = {g.record_id: g.record_bytes for g in group.groups}
    sizes, id_size = group.sizes, group.id_size
    carry = b""
    for offset, piece in pieces:
        data = np.frombuffer(piece, np.uint8)
        start = 0
        if carry:
            whole = _record_length(carry + bytes(data[: id_size + 4]), sizes, id_size, offset)
            if whole is None or len(carry) + data.size < whole:
                carry += bytes(data)
                continue
            start = whole - len(carry)
            head = np.frombuffer(carry + bytes(data[:start]), np.uint8)
            found, _ = mf4_split.split(head, id_size, sizes, wanted, offset)
            if found:
                yield found
            carry = b""
        span = SPLIT_BYTES
        while start < data.size:
            part = data[start : start + span]
            found, tail = mf4_split.split(part, id_size, sizes, wanted, offset)
            if found:
                yield found
            if start + span >= data.size:
                carry = bytes(part[tail:])
                break
            if not tail:  # one record longer than the span (a long VLSD record): a wider one
                span *= 2
            start += tail


def _record_length(head: bytes, sizes: dict[int, int], id_size: int, offset: int) -> int | None:
    """The length of the record ``head`` begins (``None``: too few of its bytes to tell)."""
    if len(head) < id_size:
        return None
    rid = int.from_bytes(head[:id_size], "little")
    size = sizes.get(rid)
    if size is None:
        raise Corrupt(offset, f"record id {rid} at byte 0 of the block's records: no channel group has it")
    if size:
        return id_size + size
    if len(head) < id_size + 4:
        return None
    return id_size + 4 + int.from_bytes(head[id_size : id_size + 4], "little")


def values(field: Field, rows: np.ndarray, first: int) -> np.ndarray:
    """A field's converted values over ``rows`` (records), ``first`` the index of the first."""
    n = rows.shape[0]
    if field.kind == "virtual":
        raw = np.arange(first, first + n, dtype=np.uint64)
    elif field.kind == "bytes":
        return rows[:, field.byte_offset : field.byte_offset + field.bit_count // 8]
    else:
        width = (field.bit_offset + field.bit_count + 7) // 8
        window = np.zeros((n, 8), np.uint8)
        window[:, :width] = rows[:, field.byte_offset : field.byte_offset + width]
        raw = window.view("<u8")[:, 0]
        if field.data_type == 4:
            raw = raw.view("<f8") if field.bit_count == 64 else raw.astype("<u4").view("<f4")
        else:
            if field.bit_offset:
                raw >>= np.uint64(field.bit_offset)
            if field.bit_count < 64:
                raw &= np.uint64((1 << field.bit_count) - 1)
            if field.data_type == 2:
                raw = raw.view(np.int64)
                if field.bit_count < 64:
                    raw = (raw ^ (1 << (field.bit_count - 1))) - (1 << (field.bit_count - 1))
    kind, table = field.conversion.kind, field.conversion.values
    if kind == 1:
        return raw.astype(np.float64) * table[1] + table[0]
    if kind == 5:
        keys, mapped = np.asarray(table[0::2]), np.asarray(table[1::2])
        order = np.argsort(keys, kind="stable")
        keys, mapped = keys[order], mapped[order]
        x = raw.astype(np.float64)
        right = np.clip(np.searchsorted(keys, x), 0, keys.size - 1)
        left = np.clip(right - 1, 0, keys.size - 1)
        nearer = np.where(np.abs(x - keys[left]) <= np.abs(keys[right] - x), left, right)
        return mapped[nearer]
    return raw
