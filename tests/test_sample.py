"""The bundled sample study: deterministic, small, what raw/README.md says it is."""

import filecmp

import pytest

from conftest import RAW
from mad_data.sample import write_sample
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
