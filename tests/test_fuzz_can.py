"""Fuzzing the CAN readers and the database loader: truncated, bit-flipped and random inputs.
The only allowed failure is an InputError (a bad frame counted under "skip" is fine too);
anything else — an IndexError, a struct.error, a hang — is a bug."""

import contextlib
import gzip
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import RAW, REPO
from mad_data.can.database import load_database
from mad_data.can.ingest import ingest_log, map_channels
from mad_data.core.config import CanSection, ResampleSection
from mad_data.core.errors import InputError

CHANNELS = {"speed_mps": {"signal": "VEHICLE_SPEED.SPEED"}, "throttle_pct": {"signal": "PEDALS.THROTTLE"}}
DATABASE, _ = load_database(RAW / "can" / "vehicle.dbc")
BAD = REPO / "tests" / "data" / "bad"


def seed_bytes(name: str, limit: int) -> bytes:
    data = (RAW / "can" / name).read_bytes()
    if name.endswith(".gz"):
        data = gzip.decompress(data)
    return data[:limit]


SEEDS = {
    ".blf": seed_bytes("D01.blf", 30000),
    ".asc": seed_bytes("D02.asc.gz", 6000),
    ".log": seed_bytes("D03.log.gz", 6000),
    ".csv": b"Time,Bus,MessageID,Message,MessageLength\n"
    + b"".join(f"{1.0 + i / 100:.6f},0,{180 if i % 2 else 705},{'00' * 8},8\n".encode() for i in range(60)),
}


def try_ingest(path: Path, skip: bool) -> None:
    can = CanSection(database="x", channels=CHANNELS, on_bad_frame="skip" if skip else "error")
    try:
        table, report = ingest_log(
            "F", path, path.name, DATABASE, map_channels(DATABASE, can, RAW), can, ResampleSection()
        )
    except InputError as exc:
        assert exc.path == str(path) and exc.message
        return
    assert report.frames_read >= 0 and len(table) >= 1
    assert np.all(np.isnan(table["speed_mps"]) | (table["speed_mps"] >= 0))


def mutate(data: bytes, draw) -> bytes:
    kind = draw(st.sampled_from(["truncate", "flip", "splice", "random"]))
    if kind == "truncate" or not data:
        return data[: draw(st.integers(0, max(len(data) - 1, 0)))]
    if kind == "flip":
        out = bytearray(data)
        for _ in range(draw(st.integers(1, 8))):
            position = draw(st.integers(0, len(out) - 1))
            out[position] ^= 1 << draw(st.integers(0, 7))
        return bytes(out)
    if kind == "splice":
        at = draw(st.integers(0, len(data)))
        return data[:at] + draw(st.binary(min_size=1, max_size=64)) + data[at:]
    return draw(st.binary(max_size=2000))


@pytest.mark.parametrize("suffix", sorted(SEEDS))
@settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), skip=st.booleans())
def test_readers_fail_only_with_input_errors(tmp_path, suffix, data, skip):
    path = tmp_path / f"fuzz{suffix}"
    path.write_bytes(mutate(SEEDS[suffix], data.draw))
    try_ingest(path, skip)


@settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_database_loader_fails_only_with_input_errors(tmp_path, data):
    text = (RAW / "can" / "vehicle.dbc").read_bytes()
    path = tmp_path / "fuzz.dbc"
    path.write_bytes(mutate(text, data.draw))
    try:
        database, warnings = load_database(path)
    except InputError as exc:
        assert exc.path == str(path)


@pytest.mark.parametrize("path", sorted(BAD.glob("*")), ids=lambda p: p.name)
def test_corpus_of_nasty_inputs(path, tmp_path):
    """Inputs that once broke a reader, or nearly did; each must give an InputError or a clean
    ingest, with both settings of on_bad_frame."""
    if path.suffix in (".dbc",):
        with contextlib.suppress(InputError):
            load_database(path)
        return
    for skip in (False, True):
        try_ingest(path, skip)
