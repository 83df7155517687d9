"""The bundled sample study: deterministic, small, what raw/README.md says it is."""

import filecmp
import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest

from conftest import RAW
from mad_data.sample import write_sample
from mad_data.sample.blf import write_blf
from mad_data.sample.roster import roster


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    out = tmp_path_factory.mktemp("sample") / "raw"
    write_sample(out, jobs=2)
    return out


def test_regenerating_the_sample_gives_identical_bytes(regenerated):
    committed = sorted(p.relative_to(RAW).as_posix() for p in RAW.rglob("*") if p.is_file())
    fresh = sorted(p.relative_to(regenerated).as_posix() for p in regenerated.rglob("*") if p.is_file())
    assert fresh == committed
    match, mismatch, errors = filecmp.cmpfiles(RAW, regenerated, committed, shallow=False)
    assert mismatch == [] and errors == []


def test_the_blf_writer_counts_from_the_headers_millisecond_without_python_can(tmp_path):
    """python-can 4.3 wrote the first frame at 0 ns; 4.6, whose bytes raw/ holds, at its offset
    from the header's millisecond: the sample's own writer must be 4.6's under any python-can."""
    t = np.array([1717405200.250168, 1717405200.260668])  # D01's first frame, then 10.5 ms on
    data = np.array([[1, 2, 3, 4, 5, 6, 7, 8], [0] * 8], dtype=np.uint8)
    path = tmp_path / "t.blf"
    write_blf(path, t, np.array([0x1A0, 0x123]), np.array([False, True]), data)
    raw = path.read_bytes()
    header = struct.unpack_from("<4sLBBBBBBBBQQLL8H8H", raw)
    assert header[:14] == (b"LOGG", 144, 5, 0, 0, 0, 2, 6, 8, 1, len(raw), 144 + 32 + 96, 2, 0)
    assert header[14:] == (2024, 6, 1, 3, 9, 0, 0, 250) + (2024, 6, 1, 3, 9, 0, 0, 261)
    signature, header_size, version, size, kind, method, inflated = struct.unpack_from("<4sHHLLH6xL4x", raw, 144)
    assert (signature, header_size, version, kind, method, inflated) == (b"LOBJ", 16, 1, 10, 2, 96)
    assert 144 + size + size % 4 == len(raw)
    stream = zlib.decompress(raw[176 : 144 + size])
    first, second = struct.unpack_from("<4sHHLLLHHQHBBL8s", stream), struct.unpack_from("<4sHHLLLHHQHBBL8s", stream, 48)
    assert first == (b"LOBJ", 32, 1, 48, 1, 2, 0, 0, 168085, 2, 0, 8, 0x1A0, bytes(range(1, 9)))
    assert second[8] == 10668039 and second[12] == 0x80000123
    code = "import sys, numpy as np; from mad_data.sample.canlogs import write_log; print('can' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout == "False\n"


def test_sample_is_small_and_has_three_log_formats():
    total = sum(p.stat().st_size for p in RAW.rglob("*") if p.is_file())
    assert total < 25 * 1024 * 1024
    suffixes = sorted({"".join(p.suffixes) for p in (RAW / "can").glob("D*")})
    assert suffixes == [".asc.gz", ".blf", ".log.gz"]
    assert "synthetic" in (RAW / "README.md").read_text().lower()


def test_roster_claims_and_drives():
    drivers = {d.driver_id: d for d in roster()}
    assert len(drivers) == 24
    assert sorted(d for d, x in drivers.items() if x.drives == "risky") == ["D03", "D11", "D17"]
    assert sorted(d for d, x in drivers.items() if x.drives == "cautious") == ["D08", "D20"]
    mismatched = sorted(d for d, x in drivers.items() if x.claims != x.drives)
    assert mismatched == ["D05", "D14", "D22"]


def test_mdsi_answers_are_integers_on_the_scale_and_the_key_covers_44_items():
    import pandas as pd

    answers = pd.read_csv(RAW / "mdsi" / "answers.csv").set_index("driver_id")
    key = pd.read_csv(RAW / "mdsi" / "key.csv")
    assert answers.shape == (24, 44)
    assert answers.isin(range(1, 7)).all().all()
    assert sorted(key["item"]) == sorted(answers.columns) and key["item"].is_unique
    assert key.groupby("factor").size().to_dict() == {
        "angry": 4,
        "anxious": 8,
        "careful": 5,
        "dissociative": 8,
        "distress-reduction": 4,
        "high-velocity": 6,
        "patient": 4,
        "risky": 5,
    }


def test_sample_refuses_to_replace_a_folder_that_is_not_a_sample(tmp_path):
    from mad_data.core.errors import InputError

    study = tmp_path / "raw"
    study.mkdir()
    (study / "precious.blf").write_bytes(b"real data")
    with pytest.raises(InputError, match="is not a mad-data sample study"):
        write_sample(study)
    assert (study / "precious.blf").read_bytes() == b"real data"
