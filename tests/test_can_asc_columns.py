"""The ASC column passes' id parse (classic lines) and fixed-character check (CAN FD lines),
against python-can: ids of every width, extended or not, and lines that only look aligned."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mad_data.can.frames import concat
from mad_data.can.readers import asc, asc_fd, iter_chunks, text
from mad_data.can.reference import read_frames

HEAD = [
    "date Mon Jun 03 09:00:00.250 am 2024",
    "base hex  timestamps absolute",
    "internal events logged",
    "Begin Triggerblock Mon Jun 03 09:00:00.250 am 2024",
]


def write(tmp_path: Path, lines: list[str]) -> Path:
    path = tmp_path / "columns.asc"
    path.write_bytes(("\r\n".join(HEAD + lines + ["End TriggerBlock"]) + "\r\n").encode())
    return path


def same_frames(path: Path) -> None:
    frames = concat(list(iter_chunks(path)))
    reference = read_frames(path)
    assert len(frames) == len(reference)
    for name in ("t", "can_id", "extended", "length"):
        assert np.array_equal(getattr(frames, name), getattr(reference, name)), name
    assert np.array_equal(frames.channel, reference.channel + 1)  # ASC's numbers; python-can counts from 0
    assert np.array_equal(frames.data, reference.data)


def columns(strings: list[str]) -> np.ndarray:
    """Strings of one width as the transposed window the column passes read (a row per column)."""
    return np.frombuffer("".join(strings).encode(), np.uint8).reshape(len(strings), -1).T.copy()


def test_leading_hex_reads_the_digits_before_the_first_other_character():
    rows = columns(["25      ", "1FFFFFFE", "18FEF100", "b4x     ", "A  B    ", "        ", "7ff1 x  ", "0000000F"])
    value, count = asc._leading_hex(rows)
    assert value.tolist() == [0x25, 0x1FFFFFFE, 0x18FEF100, 0xB4, 0xA, 0, 0x7FF1, 0xF]
    assert count.tolist() == [2, 8, 8, 2, 1, 0, 4, 8]


def test_classic_ids_of_every_width_in_padded_columns_in_bulk_as_python_can(tmp_path, monkeypatch):
    lines = []
    rng = np.random.default_rng(7)
    for k in range(320):
        digits = 1 + k % 8
        extended = digits > 3 or k % 3 == 0
        ident = f"{int(rng.integers(1, 16**digits)) & 0x1FFFFFFF:0{digits}X}"[-digits:]
        if not extended:
            ident = f"{int(ident, 16) & 0x7FF:X}"
        name = ident + ("x" if k % 2 else "X") * extended
        dlc = k % 9
        payload = " ".join(f"{b:02X}" for b in rng.integers(0, 256, dlc))
        lines.append(f"{k * 0.01:11.6f} {1 + k % 2}  {name:<15} Rx   d {dlc} {payload}  Length = 1 BitCount = 2 ID = 3")
    path = write(tmp_path, lines)
    slow = []
    original = asc._lines_one_by_one
    monkeypatch.setattr(asc, "_lines_one_by_one", lambda *a: slow.append(a[4].size) or original(*a))
    same_frames(path)
    assert slow == [len(HEAD) + 1]  # the header and the end line only: every frame line in bulk


@pytest.mark.parametrize(
    ("bad", "problem"),
    [
        ("   0.100000 1  A  B            Rx   d 1 00", "not an ASC header"),  # a space inside the id
        ("   0.100000 1  1FFFFFFFF       Rx   d 1 00", "not an ASC header"),  # nine digits
        ("   0.100000 1  12xx            Rx   d 1 00", "not an ASC header"),
    ],
)
def test_an_id_that_only_looks_aligned_is_not_read_by_the_column_pass(tmp_path, bad, problem):
    good = [f"{k * 0.01:11.6f} 1  {'2C1':<15} Rx   d 2 0{k % 10} 00" for k in range(40)]
    path = write(tmp_path, good[:20] + [bad] + good[20:])
    buf, line_start, line_end = text.block_lines(path.read_bytes())
    layout = asc._layout_of(path.read_bytes().split(b"\r\n")[4])
    ok, _ = asc._by_layout(buf, line_start, line_end, layout)
    assert not ok[4 + 20] and ok[4:24].sum() == 20
    chunks = list(iter_chunks(path))
    assert sum(len(c) for c in chunks) == 40
    bad_lines = [error for chunk in chunks for error in chunk.bad]
    assert [error.line for error in bad_lines] == [25] and problem in str(bad_lines[0])


def fd_line(t: float, name: str, dlc: int, payload: bytes) -> str:
    data = " ".join(f"{b:02X}" for b in payload)
    return (
        f"{t:11.6f} CANFD {1:3d} Rx {name:>8}  {'':>32} 1 0 {dlc:x} {len(payload):2d} {data}"
        "   102203  130   303000 b0000a80 46500250 460a0250 20011736 20010205"
    )


def test_fd_ids_of_every_width_and_every_dlc_by_the_fd_layouts_as_python_can(tmp_path, monkeypatch):
    lengths = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64]
    rng = np.random.default_rng(5)
    lines = []
    for k in range(16 * 9):
        digits = 1 + k % 8
        ident = f"{int(rng.integers(1, 16**digits)) & 0x1FFFFFFF:X}"
        name = ident + ("x" if digits > 3 else "")
        dlc = k % 16
        lines.append(fd_line(k * 0.01, name, dlc, bytes(rng.integers(0, 256, lengths[dlc], dtype=np.uint8))))
    path = write(tmp_path, lines)
    tokenized = []
    original = asc_fd.fd_lines
    monkeypatch.setattr(
        asc, "fd_lines", lambda buf, s, e, rows, *a: tokenized.append(rows.size) or original(buf, s, e, rows, *a)
    )
    same_frames(path)
    assert tokenized == [len(HEAD) + 1]  # only the header and end lines: every FD line fitted a layout


@pytest.mark.parametrize("broken", ["CANFE", "Rx.", "dot", "gap"])
def test_an_fd_line_off_its_fixed_columns_is_left_to_the_slower_passes(tmp_path, broken):
    lines = [fd_line(k * 0.01, "2C1", 8, bytes(range(k, k + 8))) for k in range(30)]
    odd = fd_line(0.305, "2C1", 8, bytes(8))
    odd = {
        "CANFE": odd.replace("CANFD", "CANFE"),
        "Rx.": odd.replace(" Rx ", " Rxx"),
        "dot": odd.replace("0.305000", "0,305000"),
        "gap": odd.replace(" 1 0 8  8", " 1 0x8  8"),
    }[broken]
    path = write(tmp_path, lines + [odd])
    data = path.read_bytes()
    buf, line_start, line_end = text.block_lines(data)
    layout = asc_fd.learn_fd(data.split(b"\r\n")[4])
    ok, _ = asc_fd.by_fd_layout(buf, line_start, line_end, layout)
    assert ok[4:34].all() and not ok[34]
