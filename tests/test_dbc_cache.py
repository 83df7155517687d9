"""The compiled database cache (mad_data.can.compiled): the same decoded values with and without
it, against cantools; no cantools or pandas in a warm-cache ``mad-data ingest``; a bad entry
ignored and rebuilt; one compile for processes that start together."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mad_data.can import compiled
from mad_data.can.compiled import cache_dir, load_compiled
from mad_data.can.database import load_database
from mad_data.can.decode import decode, plan_problem, plan_signal

REPO = Path(__file__).resolve().parents[1]
SAMPLE_DBC = REPO / "mad_data" / "sample" / "vehicle.dbc"
sys.path.insert(0, str(REPO / "benchmarks"))
from can_traffic import benchmark_dbc, frames, write_blf  # noqa: E402

CHANNELS = [
    "--channel",
    "speed_mps=VEHICLE_SPEED.SPEED",
    "--channel",
    "throttle_pct=PEDALS.THROTTLE",
    "--channel",
    "steering_deg=STEERING.STEER_ANGLE",
]


@pytest.fixture()
def cache(tmp_path, monkeypatch) -> Path:
    """A fresh, private cache folder (and no memo of this process's earlier loads)."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(compiled, "_MEMO", {})
    return tmp_path / "cache" / "mad-data" / "dbc"


def _decoded(database, data: np.ndarray) -> dict:
    """Every decodable signal of every message over ``data``: {(message, signal): (values, rows)}."""
    out = {}
    for message in database.messages:
        for signal in message.signals:
            if plan_problem(signal) is None:
                values, rows = decode(data, plan_signal(message, signal.name))
                out[(message.name, signal.name)] = (values[rows], np.flatnonzero(rows))
    return out


@pytest.mark.parametrize("which", ["sample", "benchmark"])
def test_same_values_with_and_without_the_cache_as_cantools(cache, tmp_path, which):
    dbc = SAMPLE_DBC if which == "sample" else benchmark_dbc(tmp_path)
    oracle, _ = load_database(dbc)
    cold, _ = load_compiled(dbc)  # compiled from cantools now
    assert cache.joinpath(f"{compiled.hashlib.sha256(dbc.read_bytes()).hexdigest()}.json").is_file()
    compiled._MEMO.clear()
    warm, _ = load_compiled(dbc)  # read back from the JSON entry
    assert warm is not cold
    data = np.random.default_rng(11).integers(0, 256, size=(4000, 8), dtype=np.uint8)
    # random bytes: the multiplexer PAGE (2 bits) takes its defined pages 0-2 and the undefined 3
    got_cold, got_warm = _decoded(cold, data), _decoded(warm, data)
    assert got_cold.keys() == got_warm.keys() == {(m.name, s.name) for m in oracle.messages for s in m.signals}
    for key, (values, rows) in got_warm.items():
        np.testing.assert_array_equal(values, got_cold[key][0])
        np.testing.assert_array_equal(rows, got_cold[key][1])
        message = oracle.get_message_by_name(key[0])
        expected = {}
        for row in range(data.shape[0]):
            try:
                decoded = message.decode(bytes(data[row]), decode_choices=False)
            except Exception:  # noqa: S112
                continue  # an undefined page: cantools refuses the frame
            if key[1] in decoded:
                expected[row] = float(decoded[key[1]])
        carried = {int(r): float(v) for r, v in zip(rows, values, strict=True) if int(r) in expected}
        assert carried == expected, key  # bit-identical floats, rows of the undefined page aside
    # the multiplexed signals and the signed Motorola one are among those compared
    assert ("CLUSTER_INFO", "FUEL_LEVEL") in got_warm and ("STEERING", "STEER_ANGLE") in got_warm
    for message in oracle.messages:
        mine = warm.get_message_by_frame_id(message.frame_id)
        assert (mine.name, mine.length, mine.is_extended_frame) == (
            message.name,
            message.length,
            message.is_extended_frame,
        )
        for signal in message.signals:
            other = mine.get_signal_by_name(signal.name)
            for name in ("minimum", "maximum", "unit", "scale", "offset", "multiplexer_signal"):
                assert getattr(other, name) == getattr(signal, name), (signal.name, name)


#: what a warm ingest of a BLF log loads none of: the parser, python-can, pandas, and the other
#: formats' readers (the MF4 one brings asammdf's machinery), typer and click (cli_single parses it)
HEAVY = (
    "cantools",
    "can",
    "pandas",
    "asammdf",
    "mad_data.can.readers.mf4",
    "mad_data.can.readers.asc",
    "typer",
    "click",
)


def _ingest(log: Path, dbc: Path, out: Path, env: dict, check: str = "") -> subprocess.CompletedProcess:
    code = (
        "import sys, runpy; sys.argv = ['mad-data', 'ingest', *sys.argv[1:]]\n"
        "try:\n    runpy.run_module('mad_data.cli', run_name='__main__')\n"
        "except SystemExit as exc:\n"
        f"    print('MODULES', {check!r} and ','.join(m for m in {HEAVY!r} if m in sys.modules))\n"
        "    raise\n"
    )
    command = [sys.executable, "-c", code, str(log), "--dbc", str(dbc), *CHANNELS, "--out", str(out), "-q"]
    return subprocess.run(command, capture_output=True, text=True, env=env, cwd=REPO, check=False)


def test_warm_cache_ingest_imports_no_cantools_and_writes_the_same_bytes(tmp_path):
    dbc = benchmark_dbc(tmp_path)
    log = tmp_path / "log.blf"
    write_blf(log, *frames(30_000, seed=5))
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache"), "PYTHONPATH": str(REPO)}
    cold = _ingest(log, dbc, tmp_path / "cold.parquet", env, "yes")
    assert cold.returncode == 0, cold.stderr
    assert "cantools" in cold.stdout.split("MODULES")[1]  # the first run parses with cantools
    warm = _ingest(log, dbc, tmp_path / "warm.parquet", env, "yes")
    assert warm.returncode == 0, warm.stderr
    assert warm.stdout.split("MODULES")[1].strip() == ""  # none of HEAVY
    assert (tmp_path / "warm.parquet").read_bytes() == (tmp_path / "cold.parquet").read_bytes()
    # and the same bytes as the build's writer (pandas, write_parquet) of the in-process table
    from mad_data.can.tools import ingest_one
    from mad_data.core.writers import write_parquet

    outcome = ingest_one(
        log,
        dbc,
        {"speed_mps": "VEHICLE_SPEED.SPEED", "throttle_pct": "PEDALS.THROTTLE", "steering_deg": "STEERING.STEER_ANGLE"},
        tmp_path / "third.parquet",
    )
    write_parquet(outcome.table, tmp_path / "pandas.parquet")
    assert (tmp_path / "pandas.parquet").read_bytes() == (tmp_path / "warm.parquet").read_bytes()
    assert outcome.rows == len(outcome.table) > 100


@pytest.mark.parametrize(
    "spoil",
    [
        lambda text: text[: len(text) // 2],  # cut short
        lambda text: "not json",
        lambda text: text.replace('"format":1', '"format":0'),  # an older layout
        lambda text: text.replace('"signals":[[', '"signals":[[7,'),  # a signal of the wrong shape
        lambda text: json.dumps({**json.loads(text), "messages": "x"}),
    ],
)
def test_a_bad_entry_is_ignored_and_rebuilt(cache, spoil):
    load_compiled(SAMPLE_DBC)
    (entry,) = cache.glob("*.json")
    good = entry.read_text()
    entry.write_text(spoil(good))
    compiled._MEMO.clear()
    database, _ = load_compiled(SAMPLE_DBC)
    assert [m.name for m in database.messages] == ["STEERING", "VEHICLE_SPEED", "ENGINE", "PEDALS", "CLUSTER_INFO"]
    assert json.loads(entry.read_text()) == json.loads(good)  # rewritten whole
    assert sorted(p.name for p in cache.iterdir()) == sorted([entry.name, entry.stem + ".lock"])  # no temp files


def test_cache_folder_follows_xdg_cache_home(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache_dir() == tmp_path / "mad-data" / "dbc"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/dir")  # the spec: a relative path is ignored
    assert cache_dir() == Path.home() / ".cache" / "mad-data" / "dbc"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert cache_dir() == Path.home() / ".cache" / "mad-data" / "dbc"


def test_an_unwritable_cache_only_costs_the_speed(monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))  # a file where the folder would be
    monkeypatch.setattr(compiled, "_MEMO", {})
    database, warnings = load_compiled(SAMPLE_DBC)
    assert database.get_message_by_name("PEDALS").get_signal_by_name("BRAKE").scale == 0.1
    assert warnings == []


def test_warnings_name_the_path_given_now(cache, tmp_path):
    text = SAMPLE_DBC.read_text().replace("VAL_ 416 GEAR", "VAL_ 416 GEAR_TYPO")  # an unused value table
    first, second = tmp_path / "a" / "car.dbc", tmp_path / "b" / "same.dbc"
    for path in (first, second):
        path.parent.mkdir()
        path.write_text(text)
    _, warned = load_compiled(first)
    _, again = load_compiled(second)  # the same content: the entry compiled for the first path
    assert len(list(cache.glob("*.json"))) == 1
    assert warned == load_database(first)[1] and warned[0].startswith(f"{first}:")
    assert again == load_database(second)[1] and again[0].startswith(f"{second}:")


def test_processes_that_start_together_compile_once(tmp_path):
    dbc = benchmark_dbc(tmp_path)
    code = (
        "import sys; from mad_data.can.compiled import load_compiled; load_compiled(sys.argv[1]); "
        "print('cantools' in sys.modules)"
    )
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache"), "PYTHONPATH": str(REPO)}
    started = [
        subprocess.Popen([sys.executable, "-c", code, str(dbc)], stdout=subprocess.PIPE, text=True, env=env)
        for _ in range(3)
    ]
    said = [p.communicate()[0].strip() for p in started]
    assert all(p.returncode == 0 for p in started)
    assert sorted(said) == ["False", "False", "True"]  # one parsed; the others waited and read its entry


def test_importing_ingest_loads_no_pydantic_cantools_or_pandas():
    code = (
        "import sys, mad_data.can.ingest; "
        "print(','.join(m for m in ('pydantic', 'cantools', 'can', 'pandas', 'pyarrow') if m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(REPO)}
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == ""


def test_the_cache_stamps_cantools_version_as_importlib_metadata_reads_it(monkeypatch):
    """Read from the dist-info without importing importlib.metadata (~0.03 s of a warm ingest);
    importlib.metadata's answer when the package is not beside one dist-info."""
    from importlib.metadata import version

    assert compiled._cantools_version() == version("cantools")
    code = "import sys\nfrom mad_data.can.compiled import _stamp\n_stamp()\nprint('importlib.metadata' in sys.modules)"
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(REPO)}
    )
    assert done.stdout.strip() == "False", done.stderr
    import importlib.util

    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    assert compiled._cantools_version() == version("cantools")
