"""The checks every CAN log reader must pass, as one base class each format subclasses (the way
python-can's ``logformats_test.py`` runs one reader/writer battery per format): this module is
not collected itself (its name does not start with ``test_``); ``tests/test_reader_battery.py``
holds one small subclass per format, each saying what its format can hold.

A subclass sets:

- ``suffix``: the log's suffix, a key of :data:`mad_data.can.readers.READERS`;
- ``fd``, ``remote``, ``error``: the format (and python-can's writer of it) keeps CAN FD, remote
  and error frames, so the battery writes them;
- ``extended_flag``: the format says a frame is extended (a 29-bit id below 0x800 stays one);
- ``channels``: the format keeps the bus channel; ``channel_base``: the toolkit's channel is
  the written 0-based one plus this (BLF, ASC and TRC number channels from 1, as their files
  do); ``python_can_channel_base`` the same against python-can's reading, where that differs;
- ``gzip``: the format may be read gzip-compressed; ``binary``: a cut file is an error, not fewer
  lines (a text log cut between lines is just a shorter log);
- ``chunk_knobs``: ``(module, attribute, sizes)`` that set how much of the file one chunk reads;
  the frames must not depend on them;
- ``python_can_reads``: python-can reads the format (the frames are compared with its
  ``LogReader`` as well as with what was written); ``write`` when python-can does not write it.

Every frame written is compared field by field (time, id, extended flag, channel, length,
payload bytes, zero padding); remote and error frames must be dropped (a ``FrameChunk`` holds
data frames only).
"""

from __future__ import annotations

import gzip
import inspect
import os
import time
from contextlib import contextmanager
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from mad_data.can.frames import FrameChunk, concat
from mad_data.can.readers import READERS, Reader, iter_chunks
from mad_data.core.errors import InputError

can = pytest.importorskip("can")

START = 1717405200.25  # 2024-06-03 09:00:00.250 UTC
FD_LENGTHS = (12, 16, 20, 24, 32, 48, 64)
STANDARD_IDS = (0x000, 0x001, 0x123, 0x3E1, 0x7FF)
EXTENDED_IDS = (0x800, 0x18FEF100, 0x0CF00300, 0x1FFFFFFF)
LOW_EXTENDED_IDS = (0x000, 0x123)  # 29-bit ids a format must flag to keep them extended


class ReaderBattery:
    suffix: ClassVar[str]
    fd: ClassVar[bool] = True
    remote: ClassVar[bool] = True
    error: ClassVar[bool] = True
    extended_flag: ClassVar[bool] = True
    channels: ClassVar[bool] = True
    channel_base: ClassVar[int] = 0
    python_can_channel_base: ClassVar[int | None] = None  # when python-can reads channels otherwise
    gzip: ClassVar[bool] = True
    binary: ClassVar[bool] = False
    chunk_knobs: ClassVar[tuple[tuple[object, str, tuple[int, ...]], ...]] = ()
    python_can_reads: ClassVar[bool] = True
    count: ClassVar[int] = 600

    # --- the log ---------------------------------------------------------------------------

    def messages(self) -> list:
        """``count`` frames 1.237 ms apart: payloads of every classic length, standard and
        extended ids (edge values too), two channels, and where the format holds them CAN FD
        frames of every FD length (bit rate switch on some), remote and error frames."""
        rng = np.random.default_rng(24)
        out = []
        extended = EXTENDED_IDS + (LOW_EXTENDED_IDS if self.extended_flag else ())
        for k in range(self.count):
            t = START + k * 1237e-6
            channel = k % 2 if self.channels else None
            is_ext = k % 3 == 1
            ident = extended[k % len(extended)] if is_ext else STANDARD_IDS[k % len(STANDARD_IDS)]
            base = {"timestamp": t, "arbitration_id": ident, "is_extended_id": is_ext, "channel": channel}
            if self.remote and k % 29 == 7:
                out.append(can.Message(**base, is_remote_frame=True, dlc=k % 9))
            elif self.error and k % 31 == 11:
                out.append(can.Message(timestamp=t, is_error_frame=True, channel=channel, arbitration_id=0))
            elif self.fd and k % 7 == 3:
                size = FD_LENGTHS[(k // 7) % len(FD_LENGTHS)]
                data = rng.integers(0, 256, size, dtype=np.uint8).tobytes()
                out.append(can.Message(**base, data=data, is_fd=True, bitrate_switch=k % 2 == 0))
            else:
                out.append(can.Message(**base, data=rng.integers(0, 256, k % 9, dtype=np.uint8).tobytes()))
        return out

    def write(self, path: Path, messages: list) -> Path:
        """The log as python-can writes it (by suffix)."""
        with can.Logger(str(path)) as writer:
            for message in messages:
                writer.on_message_received(message)
        return path

    @pytest.fixture()
    def log(self, tmp_path) -> tuple[Path, list]:
        messages = self.messages()
        with _utc():  # python-can's ASC writer dates the log in local time; the reader reads UTC
            return self.write(tmp_path / f"bus{self.suffix}", messages), messages

    # --- what a reading must be ------------------------------------------------------------

    def data_frames(self, messages: list) -> list:
        return [m for m in messages if not m.is_remote_frame and not m.is_error_frame]

    def assert_frames(self, ours: FrameChunk, expected: list, channel_base: int | None, delta: float) -> None:
        """``ours`` are ``expected`` (python-can messages), field by field; ``channel_base``
        ``None``: the channel is not compared (the reader of the expected frames does not say it)."""
        assert ours.bad == [], [str(e) for e in ours.bad[:3]]
        assert len(ours) == len(expected)
        assert np.abs(ours.t - np.array([m.timestamp for m in expected])).max(initial=0) <= delta
        assert ours.can_id.tolist() == [m.arbitration_id for m in expected]
        assert ours.extended.tolist() == [m.is_extended_id for m in expected]
        assert ours.length.tolist() == [len(m.data) for m in expected]
        if channel_base is not None:
            assert ours.channel.tolist() == [_bus(m.channel) + channel_base for m in expected]
        for row, message in enumerate(expected):
            assert ours.data[row, : ours.length[row]].tobytes() == bytes(message.data), (row, message)
        widths = np.arange(ours.data.shape[1])[None, :] >= ours.length[:, None]
        assert not ours.data[widths].any(), "payload padding is not zero"

    @staticmethod
    def read(path: Path, **options) -> FrameChunk:
        return concat(list(iter_chunks(path, **options)))

    # --- the checks ------------------------------------------------------------------------

    def test_is_a_registered_reader_of_the_one_signature(self):
        """The format's entry is a :class:`Reader`, its reader has the dispatcher's signature:
        the path first, ``limits`` and ``keep`` by keyword only."""
        entry = READERS[self.suffix]
        assert isinstance(entry, Reader)
        signature = inspect.signature(entry.read)
        assert [(p.name, p.kind) for p in signature.parameters.values()] == [
            ("path", inspect.Parameter.POSITIONAL_ONLY),
            ("limits", inspect.Parameter.KEYWORD_ONLY),
            ("keep", inspect.Parameter.KEYWORD_ONLY),
        ]
        assert signature.parameters.keys() == inspect.signature(iter_chunks).parameters.keys()

    def test_frames_are_those_written(self, log):
        path, messages = log
        self.assert_frames(
            self.read(path), self.data_frames(messages), self.channel_base if self.channels else None, 1e-6
        )

    def test_frames_equal_python_cans(self, log):
        if not self.python_can_reads:
            pytest.skip(f"python-can has no reader of this {self.suffix} layout")
        path, _ = log
        with can.LogReader(str(path)) as reader:
            theirs = list(reader)
        ours = self.read(path)
        if self.remote:
            assert any(m.is_remote_frame for m in theirs), "the log holds no remote frame to drop"
        if self.error:
            assert any(m.is_error_frame for m in theirs), "the log holds no error frame to drop"
        if self.fd:
            assert any(len(m.data) > 8 for m in theirs), "the log holds no CAN FD frame"
        kept = self.data_frames(theirs)
        if kept and kept[0].timestamp < 1e9:  # python-can's ASC reader counts from the log's start
            shift = ours.t[0] - kept[0].timestamp  # (that ours are absolute: the test above)
            for message in kept:
                message.timestamp += shift
        base = self.channel_base if self.python_can_channel_base is None else self.python_can_channel_base
        self.assert_frames(ours, kept, base if self.channels else None, 1e-6)

    def test_chunk_boundaries_do_not_change_the_frames(self, log, monkeypatch):
        if not self.chunk_knobs:
            pytest.skip(f"the {self.suffix} reader has no chunk size to vary")
        path, messages = log
        expected = self.data_frames(messages)
        base = self.channel_base if self.channels else None
        for module, name, sizes in self.chunk_knobs:
            for size in sizes:
                monkeypatch.setattr(module, name, size)
                chunks = list(iter_chunks(path))
                assert len(chunks) > 1 or size == max(sizes), f"{name} = {size} gave one chunk"
                assert sum(len(c) for c in chunks) == len(expected)
                self.assert_frames(concat(chunks), expected, base, 1e-6)
            monkeypatch.undo()

    def test_keep_spares_payloads_not_frames(self, log):
        """``keep(ids, extended)`` may spare a reader the payloads of other frames, never their
        time, id, flag, channel or length, nor any byte of the frames kept."""
        path, messages = log
        wanted = STANDARD_IDS[2]
        full = self.read(path)
        some = self.read(path, keep=lambda ids, ext: (ids == wanted) & ~ext)
        for name in ("t", "can_id", "extended", "channel", "length"):
            assert getattr(some, name).tolist() == getattr(full, name).tolist(), name
        rows = (full.can_id == wanted) & ~full.extended
        assert rows.sum() > 10
        width = full.data.shape[1]
        assert some.data.shape[1] <= width
        padded = np.pad(some.data, ((0, 0), (0, width - some.data.shape[1])))
        assert np.array_equal(padded[rows], full.data[rows])

    def test_an_empty_log_has_no_frames(self, tmp_path):
        path = self.write(tmp_path / f"empty{self.suffix}", [])
        chunks = list(iter_chunks(path))
        assert sum(len(c) for c in chunks) == 0
        assert [str(e) for c in chunks for e in c.bad] == []

    def test_a_zero_byte_file_is_no_frames_or_an_error_naming_it(self, tmp_path):
        path = tmp_path / f"zero{self.suffix}"
        path.write_bytes(b"")
        try:
            chunks = list(iter_chunks(path))
        except InputError as exc:
            assert exc.path == str(path) and str(exc).startswith(f"{path}")
        else:
            assert sum(len(c) for c in chunks) == 0 and not [e for c in chunks for e in c.bad]

    def test_a_cut_log_is_an_error_or_the_frames_before_the_cut(self, log, tmp_path):
        """A binary log cut anywhere is an :class:`InputError` naming it; a text log cut inside a
        line reads as the frames before that line, the cut line at most a bad line named by its
        number (a cut can leave a shorter valid line: only the last frame may differ), or is
        refused with an :class:`InputError` naming that line."""
        path, messages = log
        raw = path.read_bytes()
        expected = self.data_frames(messages)
        for fraction in (0.25, 0.5, 0.9, 0.999):
            cut = tmp_path / f"cut{int(fraction * 1000)}{self.suffix}"
            cut.write_bytes(raw[: int(len(raw) * fraction)])
            if self.binary:
                with pytest.raises(InputError) as caught:
                    self.read(cut)
                assert caught.value.path == str(cut) and str(caught.value).startswith(f"{cut}:")
                continue
            lines = raw[: int(len(raw) * fraction)].count(b"\n") + 1
            try:
                got = self.read(cut)
            except InputError as exc:  # refusing the log is fine, if it names the cut line
                assert (exc.path, exc.line) == (str(cut), lines), str(exc)
                continue
            assert all(e.path == str(cut) and e.line == lines for e in got.bad), [str(e) for e in got.bad]
            assert len(got) >= len(expected) * fraction * 0.7 - 5  # not cut short before the cut
            exact = len(got) - 1
            got_head = got.take(np.arange(len(got)) < exact)
            got_head.bad = []
            self.assert_frames(got_head, expected[:exact], self.channel_base if self.channels else None, 1e-6)

    def test_gzip(self, log, tmp_path):
        """A gzipped text log reads as the log; a cut gzip is an error naming the file; a gzipped
        binary log is refused, saying to gunzip it."""
        path, messages = log
        packed = tmp_path / f"packed{self.suffix}.gz"
        packed.write_bytes(gzip.compress(path.read_bytes(), mtime=0))
        if not self.gzip:
            with pytest.raises(InputError, match="read uncompressed .* gunzip it first") as caught:
                self.read(packed)
            assert caught.value.path == str(packed)
            return
        self.assert_frames(
            self.read(packed), self.data_frames(messages), self.channel_base if self.channels else None, 1e-6
        )
        cut = tmp_path / f"cut{self.suffix}.gz"
        cut.write_bytes(packed.read_bytes()[:-12])
        with pytest.raises(InputError, match="truncated gzip") as caught:
            self.read(cut)
        assert caught.value.path == str(cut)


def _bus(channel) -> int:
    """python-can's channel as a number: ``1`` → 1, ``"can1"`` → 1 (candump's interfaces)."""
    return channel if isinstance(channel, int) else int(str(channel).lstrip("vcan") or -1)


@contextmanager
def _utc():
    before = os.environ.get("TZ")
    os.environ["TZ"] = "UTC"
    _tzset()
    try:
        yield
    finally:
        if before is None:
            del os.environ["TZ"]
        else:
            os.environ["TZ"] = before
        _tzset()


def _tzset() -> None:
    if hasattr(time, "tzset"):  # not on Windows, whose python-can writes local time as it is
        time.tzset()
