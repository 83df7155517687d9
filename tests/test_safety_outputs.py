"""Every command that writes keeps the build's rule (issue 26, points 1 and 8): never an input, never
inside another command's output, never a file or folder it did not write unless ``--force``; one
``error:`` line, exit 2, every input and every file it did not write byte-identical afterwards; and
a full disk or a signal leaves no temporary file or folder behind."""

from __future__ import annotations

import errno
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_tools import small_log

from conftest import RAW, shared
from mad_data.engine.guard import MARKER
from mad_data.engine.runner import sha256_file


def tree(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): sha256_file(p) for p in sorted(folder.rglob("*")) if p.is_file()}


def listing(folder: Path) -> list[str]:
    """Every path under ``folder``, hidden ones and links included."""
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


def cli(capsys, *args: str) -> tuple[int, list[str]]:
    """``mad-data ARGS`` in this process: its exit status and its standard error lines."""
    from mad_data.cli import main

    capsys.readouterr()
    argv = sys.argv
    sys.argv = ["mad-data", *args]
    try:
        with pytest.raises(SystemExit) as exit_:
            main()
    finally:
        sys.argv = argv
    return exit_.value.code, capsys.readouterr().err.strip().splitlines()


def refused(capsys, expected: str, *args: str) -> str:
    code, lines = cli(capsys, *args)
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: ") and expected in lines[0], lines
    return lines[0]


# -- single files: ingest, prompts, schemas -----------------------------------------------------------


def ingest_args(log: Path, dbc: Path, out: Path) -> list[str]:
    return ["ingest", str(log), "--dbc", str(dbc), "--channel", "speed_mps=SPEED.SPEED", "--out", str(out), "-q"]


def test_ingest_never_replaces_its_log_a_users_file_or_makes_a_folder(tmp_path, capsys):
    log, dbc = small_log(tmp_path, bad=False)
    csv_log = log.with_suffix(".csv")  # an input log named like the output
    shutil.copyfile(log, csv_log)
    mine = tmp_path / "mine.csv"
    mine.write_text("a,b\n1,2\n")
    before = tree(tmp_path)
    refused(capsys, "is the CAN log", *ingest_args(csv_log, dbc, csv_log))
    refused(capsys, "exists; the telemetry would replace it. Pass --force", *ingest_args(log, dbc, mine))
    refused(capsys, "does not exist; create it first", *ingest_args(log, dbc, tmp_path / "typo" / "t.csv"))
    link = tmp_path / "link.csv"
    link.symlink_to(mine)
    refused(capsys, "is a symbolic link", *ingest_args(log, dbc, link))
    output = tmp_path / "processed"
    output.mkdir()
    (output / MARKER).write_text('{"command": "evaluate", "files": []}\n')
    refused(capsys, "the output of mad-data evaluate", *ingest_args(log, dbc, output / "t.csv"))
    (output / MARKER).unlink()
    output.rmdir()
    link.unlink()
    assert tree(tmp_path) == before and not (tmp_path / "typo").exists()
    assert cli(capsys, *ingest_args(log, dbc, mine), "--force")[0] == 0  # asked for: replaced
    assert mine.read_text().startswith("driver_id,t_s,")


def test_ingest_on_a_full_disk_leaves_no_temporary_file(tmp_path, capsys, monkeypatch):
    import mad_data.core.writers as writers

    log, dbc = small_log(tmp_path, bad=False)
    before = listing(tmp_path)

    def full(frame, path, *args, **kwargs):
        Path(path).write_bytes(b"t_s,speed")  # half a file, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(writers, "write_csv", full)
    line = refused(capsys, "No space left on device", *ingest_args(log, dbc, tmp_path / "t.csv"))
    assert ".t.csv.tmp-" in line
    assert listing(tmp_path) == before


def test_prompts_never_replace_the_template_or_a_users_file(tmp_path, capsys):
    template = tmp_path / "demonstration_not-aligned.txt"
    template.write_text("You are a driver.\n")
    mine = tmp_path / "driver.txt"
    mine.write_text("my prompt\n")
    before = tree(tmp_path)
    args = ["prompts", "--template", str(template), "--style", "not-aligned", "--out"]
    refused(capsys, "is the template", *args, str(template))
    refused(capsys, "exists; the prompt file would replace it", *args, str(mine))
    refused(capsys, "does not exist", *args, str(tmp_path / "typo" / "x.txt"))
    assert tree(tmp_path) == before


def test_prompts_on_a_full_disk_leave_no_temporary_file(tmp_path, capsys, monkeypatch):
    import mad_data.demos.prompts as prompts

    template = tmp_path / "demonstration_not-aligned.txt"
    shutil.copyfile(shared("peer-prompts", "demonstration_not-aligned.txt"), template)
    before = listing(tmp_path)

    def full(source, target):
        raise OSError(errno.ENOSPC, "No space left on device", str(target))

    monkeypatch.setattr(prompts.os, "replace", full)
    out = tmp_path / "driver.txt"
    refused(
        capsys,
        "No space left on device",
        "prompts",
        "--template",
        str(template),
        "--style",
        "not-aligned",
        "--out",
        str(out),
    )
    assert listing(tmp_path) == before


def test_schemas_replace_only_earlier_schemas(tmp_path, capsys):
    from mad_data.schemas import schema_texts

    out = tmp_path / "schemas"
    shutil.copytree(Path(__file__).resolve().parents[1] / "schemas", out)
    (out / "manifest.schema.json").write_text('{"title": "Manifest", "old": true}\n')  # an earlier version
    assert cli(capsys, "schemas", "--out", str(out))[0] == 0
    assert (out / "manifest.schema.json").read_text() == schema_texts()["manifest.schema.json"]
    (out / "config.schema.json").write_text("my own notes\n")
    before = tree(tmp_path)
    refused(
        capsys, "config.schema.json: exists; the schema would replace it. Pass --force", "schemas", "--out", str(out)
    )
    assert tree(tmp_path) == before
    refused(capsys, "does not exist", "schemas", "--out", str(tmp_path / "typo" / "schemas"))
    assert cli(capsys, "schemas", "--out", str(out), "--force")[0] == 0
    assert tree(out) == tree(Path(__file__).resolve().parents[1] / "schemas")


def test_schemas_and_init_on_a_full_disk_leave_nothing(tmp_path, capsys, monkeypatch):
    real = Path.write_text
    calls = []

    def full(self, *args, **kwargs):
        calls.append(self)
        if len(calls) == 2:  # the second file: the disk is full
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", full)
    refused(capsys, "No space left on device", "schemas", "--out", str(tmp_path / "schemas"))
    assert listing(tmp_path) == []
    calls.clear()
    refused(capsys, "No space left on device", "init", str(tmp_path / "study"))
    assert listing(tmp_path) == []
    (tmp_path / "empty").mkdir()
    calls.clear()
    refused(capsys, "No space left on device", "init", str(tmp_path / "empty"))
    assert listing(tmp_path) == ["empty"]


# -- folders: evaluate, report, sample ----------------------------------------------------------------


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    from mad_data.evaluate.api import run_evaluation

    out = tmp_path_factory.mktemp("eval") / "results"
    run_evaluation(RAW / "runs", out, jobs=2)
    return out


def test_evaluate_writes_a_marker_listing_its_files(results):
    import json

    marker = json.loads((results / MARKER).read_text())
    assert marker["command"] == "evaluate"
    assert sorted(marker["files"] + [MARKER]) == sorted(tree(results))


def test_evaluate_never_removes_a_users_notes_or_figures(tmp_path, capsys, results):
    out = tmp_path / "results"
    shutil.copytree(results, out)
    (out / "notes.txt").write_text("my notes\n")
    (out / "figures").mkdir(exist_ok=True)
    (out / "figures" / "my_plot.png").write_bytes(b"\x89PNG")
    before = tree(tmp_path)
    refused(
        capsys,
        "holds files the last evaluate did not write (figures/my_plot.png, notes.txt); evaluate replaces",
        "evaluate",
        str(RAW / "runs"),
        "--out",
        str(out),
        "-q",
    )
    refused(capsys, "is inside the runs folder", "evaluate", str(RAW / "runs"), "--out", str(RAW / "runs" / "x"), "-q")
    refused(capsys, "holds the runs folder", "evaluate", str(RAW / "runs"), "--out", str(RAW), "-q")
    inside = out / "again"
    refused(capsys, "the output of mad-data evaluate", "evaluate", str(RAW / "runs"), "--out", str(inside), "-q")
    assert tree(tmp_path) == before


def test_report_never_removes_a_users_file_nor_writes_into_a_build_or_results(tmp_path, capsys, results, built):
    processed = tmp_path / "processed"
    shutil.copytree(built, processed)
    built = tree(processed)
    refused(capsys, "is inside", "report", "--results", str(results), "--out", str(processed / "report"), "-q")
    refused(
        capsys, "the output of mad-data build", "report", "--results", str(results), "--out", str(processed / "report")
    )
    refused(
        capsys, "is inside the processed folder", "report", "--processed", str(processed), "--out", str(processed / "r")
    )
    refused(
        capsys,
        "the output of mad-data evaluate",
        "report",
        "--processed",
        str(processed),
        "--out",
        str(results / "report"),
    )
    assert tree(processed) == built  # SHA256SUMS still match
    out = tmp_path / "report"
    assert cli(capsys, "report", "--results", str(results), "--out", str(out), "-q")[0] == 0
    assert cli(capsys, "report", "--results", str(results), "--out", str(out), "-q")[0] == 0  # its own: replaced
    (out / "mine.md").write_text("my text\n")
    before = tree(out)
    refused(
        capsys,
        "holds files the last report did not write (mine.md)",
        "report",
        "--results",
        str(results),
        "--out",
        str(out),
    )
    assert tree(out) == before
    assert cli(capsys, "report", "--results", str(results), "--out", str(out), "-q", "--force")[0] == 0
    assert not (out / "mine.md").exists()


def test_build_refuses_an_out_inside_an_evaluation(capsys, results):
    refused(
        capsys, "the output of mad-data evaluate", "build", "--raw", str(RAW), "--out", str(results / "processed"), "-q"
    )
    assert not (results / "processed").exists()


def test_sample_follows_a_link_but_never_removes_a_users_file(tmp_path, capsys):
    from mad_data.sample import write_sample

    target = tmp_path / "storage"
    shutil.copytree(RAW, target)
    (target / "notes.txt").write_text("mine\n")
    link = tmp_path / "study"
    link.symlink_to(target, target_is_directory=True)
    before = tree(target)
    refused(capsys, "holds files the sample does not write (notes.txt)", "sample", "--out", str(link), "-q")
    assert link.is_symlink() and tree(target) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["storage", "study"]
    (target / "notes.txt").unlink()
    write_sample(link)  # the sample's own folder, through the link: replaced, the link stays
    assert link.is_symlink() and tree(target) == tree(RAW)
    file_link = tmp_path / "file-link"
    file_link.symlink_to(target / "README.md")
    refused(capsys, "is a symbolic link to", "sample", "--out", str(file_link), "-q")
    assert file_link.is_symlink()


def test_sample_on_a_full_disk_leaves_nothing(tmp_path, capsys, monkeypatch):
    import mad_data.sample.study as study

    def full(folder, seed):
        Path(folder).mkdir(parents=True)
        (Path(folder) / "half.csv").write_text("x")
        raise OSError(errno.ENOSPC, "No space left on device", str(folder))

    monkeypatch.setattr(study, "write_runs", full)
    refused(capsys, "No space left on device", "sample", "--out", str(tmp_path / "study"), "-q", "-j", "1")
    assert listing(tmp_path) == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals a process")
@pytest.mark.parametrize("number, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_stopped_sample_leaves_nothing(tmp_path, number, code):
    flag = tmp_path / "paused"
    out = tmp_path / "work" / "study"
    out.parent.mkdir()
    script = (
        "import sys, time\n"
        "from pathlib import Path\n"
        "import mad_data.sample.study as s\n"
        "real = s.write_runs\n"
        "def paused(folder, seed):\n"
        "    real(folder, seed)\n"
        f"    Path({str(flag)!r}).write_text('x')\n"
        "    time.sleep(60)\n"
        "s.write_runs = paused\n"
        "from mad_data.cli import main\n"
        f"sys.argv = ['mad-data', 'sample', '--out', {str(out)!r}, '-j', '1', '-q']\n"
        "main()\n"
    )
    process = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not flag.exists() and time.time() < deadline:
        time.sleep(0.05)
    assert flag.exists(), "the sample never reached its pause"
    process.send_signal(number)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == code, stderr
    assert stderr.strip().splitlines() == ["terminated" if code == 143 else "interrupted"]
    assert listing(out.parent) == []
