"""Where the CAN bus-logging records of an MDF 4 file are, read from its blocks without asammdf.

An MDF 4 file is a tree of blocks, each ``##XX``, 4 reserved bytes, its length and its link count
(64-bit), the links, then its data. From the header block (at byte 64) the data groups (DG) are
chained; each DG holds channel groups (CG, one record layout each, told apart by a record id in
front of every record when the DG is unsorted) and links its records' data blocks; each CG
chains its channels (CN), a structure channel such as ``CAN_DataFrame`` its members through its
composition link; a channel names its conversion (CC).

:func:`bus_layout` returns a :class:`Layout` of every CAN_DataFrame channel group: where each
field lies in a record and how its raw value converts. Anything this module does not read
(column storage, array channels, VLSD payloads, conversions other than linear and value tables,
invalidation bits, local-time headers, an unfinished file) raises :class:`Unsupported`, and the
caller reads the file with asammdf instead.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field

HEADER = struct.Struct("<4sIQQ")  # id, reserved, block length, link count
_ID_VERSION = struct.Struct("<H")
_HD_DATA = struct.Struct("<QhhBBB")  # start time ns, tz offset min, dst offset min, time flags, class, flags
_DG_DATA = struct.Struct("<B")  # record id size
_CG_DATA = struct.Struct("<QQHH4xII")  # record id, cycles, flags, path separator, data bytes, inval bytes
_CN_DATA = struct.Struct("<BBBBIIIIBBH")  # type, sync, data type, bit offset, byte offset, bit count, flags, ...
_CC_DATA = struct.Struct("<BBHHHdd")  # type, precision, flags, ref count, value count, range min, max
HD_OFFSET = 64
PREFIX = "CAN_DataFrame"
#: the members of a CAN_DataFrame this reader uses (the others, Dir, EDL, BRS…, are not read)
FIELDS = ("BusChannel", "ID", "IDE", "DLC", "DataLength", "DataBytes")


class Unsupported(Exception):
    """A layout this reader does not read: the file goes to asammdf."""


class Corrupt(Exception):
    """A block that is not what links to it say: ``(offset, what)``."""

    def __init__(self, offset: int, what: str):
        super().__init__(what)
        self.offset = offset
        self.what = what


@dataclass(frozen=True)
class Conversion:
    """A channel's conversion: ``kind`` 0 none, 1 linear (``values`` = offset, factor), 5 value
    to value table without interpolation (``values`` = key, value, key, value…)."""

    kind: int = 0
    values: tuple[float, ...] = ()


@dataclass(frozen=True)
class Field:
    """A channel in a record: ``kind`` "fixed" (bits of the record), "virtual" (the record's
    index) or "bytes" (a byte array of ``bit_count // 8`` bytes at ``byte_offset``)."""

    kind: str
    data_type: int
    byte_offset: int
    bit_offset: int
    bit_count: int
    conversion: Conversion = Conversion()


@dataclass
class Group:
    """One CAN_DataFrame channel group: its index among the file's channel groups (asammdf's
    group number), record id, record count and size, the master channel and the fields."""

    index: int
    record_id: int
    cycles: int
    record_bytes: int
    time: Field
    fields: dict[str, Field]


@dataclass
class DataGroup:
    """A data group with CAN groups: its record id size, every record id's size (0: a VLSD
    record, a 4-byte length then that many bytes), the address of its data and its CAN groups."""

    id_size: int
    sizes: dict[int, int]
    data: int
    groups: list[Group] = field(default_factory=list)
    vlsd: bool = False  # VLSD records (of channels not read here) may be among the records


@dataclass
class Layout:
    start_ns: int
    data_groups: list[DataGroup]
    any_bus_group: bool  # a CAN_DataFrame group exists (even with no records)
    last_dt_unknown: bool = False
    vlsd_payloads: bool = False  # a CAN group whose payloads would be VLSD records  # an unfinished file: its last DT block's length is not written
    addresses: set[int] = field(default_factory=set)  # the blocks read, to mend that length


class Blocks:
    """Block access over the mapped file, every read bounds-checked."""

    def __init__(self, data, size: int):
        self.data = data
        self.size = size
        self.seen: set[int] = set()

    def header(self, offset: int, expected: tuple[bytes, ...]) -> tuple[bytes, int, tuple[int, ...], int]:
        """``(id, length, links, data offset)`` of the block at ``offset``, which must be one of
        ``expected``."""
        if offset % 8 or offset < HD_OFFSET or offset + HEADER.size > self.size:
            raise Corrupt(offset, f"a link to offset {offset}, outside the file or not on a block boundary")
        ident, _, length, count = HEADER.unpack_from(self.data, offset)
        self.seen.add(offset)
        if ident not in expected:
            names = " or ".join(e.decode("latin-1") for e in expected)
            shown = ident.decode("latin-1", "replace")
            raise Corrupt(offset, f"expected a {names} block, found {shown!r}")
        if length < HEADER.size + 8 * count or offset + length > self.size:
            raise Corrupt(offset, f"a {ident[2:].decode()} block of length {length} with {count} links")
        links = struct.unpack_from(f"<{count}Q", self.data, offset + HEADER.size)
        return ident, length, links, offset + HEADER.size + 8 * count

    def chain(
        self, offset: int, ident: bytes, what: str, visited: set[int] | None = None
    ) -> Iterator[tuple[int, tuple[int, ...], int]]:
        """``(offset, links, data offset)`` of each block of a chain of ``ident`` blocks linked by
        their first link, from ``offset``; :class:`Corrupt` naming the ``what`` chain when it
        comes back to a block of ``visited`` (those of the chain itself when not given)."""
        visited = set() if visited is None else visited
        while offset:
            if offset in visited:
                raise Corrupt(offset, f"the {what} chain loops")
            visited.add(offset)
            _, _, links, start = self.header(offset, (ident,))
            yield offset, links, start
            offset = links[0]

    def text(self, offset: int) -> str:
        if not offset:
            return ""
        _, length, _, start = self.header(offset, (b"##TX", b"##MD"))
        raw = bytes(self.data[start : offset + length])
        return raw.split(b"\0", 1)[0].decode("utf-8", "replace").strip()


def bus_layout(data, size: int) -> Layout:
    blocks = Blocks(data, size)
    unfinished = _identification(data, size)
    _, _, links, start = blocks.header(HD_OFFSET, (b"##HD",))
    start_ns, _, _, time_flags, _, _ = _HD_DATA.unpack_from(data, start)
    if time_flags & 1:
        raise Unsupported("a start time in local time")
    for link in links[1:]:  # the header's other blocks: known addresses, to mend a DT length
        if link and link % 8 == 0 and link + 4 <= size and bytes(data[link : link + 2]) == b"##":
            blocks.seen.add(link)
    out: list[DataGroup] = []
    any_bus = False
    counter = [0]  # asammdf numbers the channel groups that are not VLSD
    seen: set[int] = set()  # the data and channel groups read: one loop check over both chains
    for dg, dg_links, dg_start in blocks.chain(links[0], b"##DG", "data group", seen):
        group_data, has_bus = _data_group(blocks, dg, dg_links, dg_start, seen, unfinished, counter)
        any_bus |= has_bus
        if group_data.groups:
            out.append(group_data)
    vlsd = any(g.fields["DataBytes"].kind == "vlsd" for dg in out for g in dg.groups)
    return Layout(start_ns, out, any_bus, bool(unfinished & 4), vlsd_payloads=vlsd, addresses=blocks.seen)


def _identification(data, size: int) -> int:
    """The unfinished flags of the file (0 for a finished one); :class:`Unsupported` for what is
    not an MDF 4 file this reader reads."""
    if size < HD_OFFSET + HEADER.size:
        raise Unsupported("shorter than an identification and a header block")
    magic = bytes(data[:8])
    if magic not in (b"MDF     ", b"UnFinMF "):
        raise Unsupported("not an MDF file")
    if not 400 <= _ID_VERSION.unpack_from(data, 28)[0] < 500:
        raise Unsupported("not MDF version 4")
    # an unfinished file (a logger's, as CANedge writes them) may state wrong record counts and a
    # wrong length of its last DT block; the counts are not used here, the length is mended
    unfinished = _ID_VERSION.unpack_from(data, 60)[0] if magic == b"UnFinMF " else 0
    if unfinished & ~(1 | 4 | 32):
        raise Unsupported(f"an unfinished file with flags {unfinished}")
    return unfinished


def _data_group(blocks: Blocks, dg: int, dg_links, dg_start: int, seen: set, unfinished: int, counter: list[int]):
    """``(DataGroup, holds a CAN_DataFrame group)`` of the data group block at ``dg``."""
    id_size = _DG_DATA.unpack_from(blocks.data, dg_start)[0]
    if id_size not in (0, 1, 2, 4, 8):
        raise Corrupt(dg, f"record id size {id_size} (expected 0, 1, 2, 4 or 8)")
    group_data = DataGroup(id_size, {}, dg_links[2])
    any_bus = False
    for cg, cg_links, cg_start in blocks.chain(dg_links[1], b"##CG", "channel group", seen):
        record_id, cycles, flags, data_bytes, inval_bytes = _channel_group(blocks, cg, cg_links, cg_start)
        vlsd = bool(flags & 1)
        group_data.sizes[record_id] = 0 if vlsd else data_bytes + inval_bytes
        if not vlsd:
            group = _can_group(blocks, cg_links[1], counter[0], record_id, cycles, data_bytes, inval_bytes)
            if group is not None:
                any_bus = True
                if cycles or unfinished & 1:
                    group_data.groups.append(group)
            counter[0] += 1
        elif cycles or unfinished & 1:
            group_data.vlsd = True
    if group_data.groups and id_size == 0 and len(group_data.sizes) > 1:
        raise Corrupt(dg, "an unsorted data group without record ids")
    return group_data, any_bus


def _channel_group(blocks: Blocks, offset: int, links, start: int):
    if len(links) < 6:
        raise Corrupt(offset, f"a channel group block with {len(links)} links (expected at least 6)")
    record_id, cycles, flags, _, data_bytes, inval_bytes = _CG_DATA.unpack_from(blocks.data, start)
    return record_id, cycles, flags, data_bytes, inval_bytes


def _can_group(blocks: Blocks, first_cn: int, index: int, record_id: int, cycles: int, data_bytes: int, inval: int):
    """The :class:`Group` of a channel group whose channels hold a CAN_DataFrame, or ``None``."""
    master: Field | None = None
    found: dict[str, Field] = {}
    is_bus = False
    for name, info in _channels(blocks, first_cn, 0):
        kind, cn_type, sync = info[0], info[1], info[2]
        if cn_type in (2, 3):
            if sync != 1:
                raise Unsupported("a master channel that is not time")
            master = kind
            continue
        if name == PREFIX:
            is_bus = True
            continue
        if not name.startswith(PREFIX + "."):
            continue
        is_bus = True
        member = name[len(PREFIX) + 1 :]
        if member in FIELDS:
            found[member] = kind
    if not is_bus:
        return None
    if master is None:
        raise Unsupported("a CAN_DataFrame group without a time master channel")
    for needed in ("ID", "DataBytes"):
        if needed not in found:
            raise Unsupported(f"a CAN_DataFrame group without {needed}")
    if found["DataBytes"].kind not in ("bytes", "vlsd"):
        raise Unsupported("DataBytes not a fixed byte array")
    for name, member in found.items():
        end = member.byte_offset + (member.bit_offset + member.bit_count + 7) // 8
        if member.kind != "virtual" and end > data_bytes:
            raise Unsupported(f"{name} reaches past the record")
    return Group(index, record_id, cycles, data_bytes + inval, master, found)


def _channels(blocks: Blocks, first: int, depth: int):
    """``(name, (Field, type, sync))`` of a channel chain and the members of its structures."""
    for offset, links, start in blocks.chain(first, b"##CN", "channel"):
        if len(links) < 8:
            raise Corrupt(offset, f"a channel block with {len(links)} links (expected at least 8)")
        cn_type, sync, data_type, bit_offset, byte_offset, bit_count, flags, _, _, _, _ = _CN_DATA.unpack_from(
            blocks.data, start
        )
        name = blocks.text(links[2])
        composition = links[1]
        if composition:
            ident = blocks.header(composition, (b"##CN", b"##CA"))[0]
            if ident == b"##CA" or depth > 1:
                if name.startswith(PREFIX):
                    raise Unsupported(f"{name}: an array or nested structure")
            else:
                yield from _channels(blocks, composition, depth + 1)
        if name.startswith(PREFIX) or cn_type in (2, 3):
            yield (
                name,
                (
                    _field(blocks, links, cn_type, data_type, bit_offset, byte_offset, bit_count, flags, name),
                    cn_type,
                    sync,
                ),
            )


def _field(blocks: Blocks, links, cn_type, data_type, bit_offset, byte_offset, bit_count, flags, name) -> Field:
    if flags & 0x2 and name != PREFIX:  # an invalidation bit: asammdf would mask such samples
        raise Unsupported(f"{name}: invalidation bits")
    if cn_type in (3, 6):
        return Field("virtual", 0, 0, 0, 0, _conversion(blocks, links[4], name))
    if cn_type == 1 and name == PREFIX + ".DataBytes":  # payloads in VLSD records: not read here
        return Field("vlsd", data_type, byte_offset, bit_offset, bit_count)
    if cn_type not in (0, 2):
        if name == PREFIX:
            return Field("bytes", data_type, byte_offset, 0, bit_count)
        raise Unsupported(f"{name}: channel type {cn_type}")
    if data_type == 10:
        if bit_offset or bit_count % 8:
            raise Unsupported(f"{name}: a byte array not on byte boundaries")
        return Field("bytes", data_type, byte_offset, 0, bit_count)
    if name == PREFIX:
        return Field("bytes", data_type, byte_offset, 0, bit_count)
    integer = data_type in (0, 2) and 1 <= bit_count <= 64 and bit_offset + bit_count <= 64
    floating = data_type == 4 and bit_count in (32, 64) and not bit_offset
    if not (integer or floating):
        raise Unsupported(f"{name}: data type {data_type} of {bit_count} bits")
    return Field("fixed", data_type, byte_offset, bit_offset, bit_count, _conversion(blocks, links[4], name))


def _conversion(blocks: Blocks, offset: int, name: str) -> Conversion:
    if not offset:
        return Conversion()
    _, _, links, start = blocks.header(offset, (b"##CC",))
    kind, _, _, refs, count, _, _ = _CC_DATA.unpack_from(blocks.data, start)
    if start + _CC_DATA.size + 8 * count > offset + blocks.header(offset, (b"##CC",))[1]:
        raise Corrupt(offset, f"a conversion block of {count} values longer than the block")
    values = struct.unpack_from(f"<{count}d", blocks.data, start + _CC_DATA.size)
    if kind == 0:
        return Conversion()
    if kind == 1 and count == 2:
        return Conversion(1, values)
    if kind == 5 and count >= 2 and count % 2 == 0 and not refs:
        return Conversion(5, values)
    raise Unsupported(f"{name}: conversion type {kind}")
