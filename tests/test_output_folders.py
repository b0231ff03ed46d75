"""One folder rule for every verb that writes (rsdac_drake.study.folders): ``run``,
``campaign`` and ``tune`` refuse, replace and keep exactly the same folders,
and a user's file is never touched, even with --force."""

import json
import os
import re
import stat
import textwrap

import pytest

from dask_cluster import local_client
from rsdac_drake.study import campaign as cp
from rsdac_drake.study import cli
from rsdac_drake.study import folders

distributed = pytest.importorskip("dask.distributed")

SCENARIO = """\
description: "folder rule test"
robot:
  nominal_model: package://rsdac_drake/two_link/two_link_nominal.urdf
  true_model: package://rsdac_drake/two_link/two_link_true.urdf
trajectory: !Sinusoids
  q0: [0.3, 0.5]
  amplitude: [0.6, 0.8]
  frequency: [0.25, 0.35]
controllers:
  - {kind: idc}
duration: 0.1
settle_time: 0.05
"""

CAMPAIGN = """\
description: folder rule test campaign
scenario: scenario.yaml
draws: 1
seed: 1
dimensions:
  - {name: robot.mismatch.mass_scale, range: [0.9, 1.1]}
controllers: [idc]
duration: 0.1
"""

TUNE = """\
campaign: c.yaml
draws: 1
validation_draws: 1
trials: 1
controllers:
  - label: idc
    space: [{name: gains.mu, range: [5.0, 20.0], log: true}]
"""


@pytest.fixture(scope="module")
def scheduler():
    with local_client(1) as client:
        yield client.scheduler.address


@pytest.fixture(params=["run", "campaign", "tune"])
def verb(request, tmp_path, scheduler):
    """verb(out, *extra) -> exit code, for ``run`` or ``campaign``."""
    (tmp_path / "scenario.yaml").write_text(SCENARIO, encoding="utf-8")
    (tmp_path / "c.yaml").write_text(textwrap.dedent(CAMPAIGN),
                                     encoding="utf-8")
    (tmp_path / "t.yaml").write_text(TUNE, encoding="utf-8")

    def call(out, *extra):
        if request.param == "run":
            argv = ["run", str(tmp_path / "scenario.yaml"), "--out", str(out)]
        else:
            source = "c.yaml" if request.param == "campaign" else "t.yaml"
            argv = [request.param, str(tmp_path / source), "--out", str(out),
                    "--scheduler", scheduler]
        return cli.main(argv + list(extra))
    call.name = request.param
    call.kind = {"run": folders.RUN_FOLDER,
                 "campaign": folders.CAMPAIGN_FOLDER,
                 "tune": folders.TUNE_FOLDER}[request.param]
    call.probe = {"run": "metrics.json", "campaign": "runs.csv",
                  "tune": "trials.parquet"}[request.param]
    return call


def _inputs(tmp_path):
    return {"scenario.yaml", "c.yaml", "t.yaml"}


def test_existing_folder_needs_force_and_force_replaces_it(verb, tmp_path,
                                                           capsys):
    out = tmp_path / "out"
    assert verb(out) == 0
    manifest = json.loads((out / verb.kind.manifest).read_text())
    assert verb.probe in manifest["files"]
    # The manifest lists exactly the files in the folder.
    assert set(manifest["files"]) == set(
        folders.relative_files(out)) - {verb.kind.manifest}
    first = (out / verb.probe).stat().st_mtime_ns
    capsys.readouterr()
    assert verb(out) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / verb.probe).stat().st_mtime_ns == first  # untouched
    assert verb(out, "--force") == 0
    assert (out / verb.probe).stat().st_mtime_ns != first  # replaced


@pytest.mark.parametrize("setup, expected", [
    ("own_folder", r"is not a (campaign |tune )?results folder written by "
     r"rsdac-drake"),
    ("plain_file", r"exists and is not a folder"),
    ("results_plus_own_file", r"holds files rsdac-drake did not write "
     r"\(my_analysis.ipynb\)"),
])
def test_force_refuses_what_this_program_did_not_write(
        verb, tmp_path, capsys, setup, expected):
    out = tmp_path / "precious"
    if setup == "own_folder":
        out.mkdir()
        (out / "my_analysis.ipynb").write_text("years of work")
    elif setup == "plain_file":
        out.write_text("years of work")
    else:
        assert verb(out) == 0
        (out / "my_analysis.ipynb").write_text("years of work")
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    stamps = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*")
              if p.is_file()}
    capsys.readouterr()
    assert verb(out, "--force") == 2
    err = capsys.readouterr().err
    assert re.search(expected, err), err
    assert "left alone" in err
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    target = out if setup == "plain_file" else out / "my_analysis.ipynb"
    assert target.read_text() == "years of work"


def test_a_user_file_survives_resume(verb, tmp_path, capsys):
    if verb.name == "run":
        pytest.skip("only campaign and tune have --resume")
    out = tmp_path / "out"
    assert verb(out) == 0
    (out / "my_analysis.ipynb").write_text("mine")
    assert verb(out, "--resume") == 0
    assert (out / "my_analysis.ipynb").read_text() == "mine"
    # and --force still refuses it afterwards
    assert verb(out, "--force") == 2
    assert (out / "my_analysis.ipynb").read_text() == "mine"


def test_out_dot_is_refused_cleanly(verb, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for extra in ((), ("--force",)):
        assert verb(".", *extra) == 2
        assert "working directory" in capsys.readouterr().err
    assert {p.name for p in tmp_path.iterdir()} == _inputs(tmp_path)


def test_an_empty_folder_is_used_and_modes_are_the_usual(verb, tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    umask = os.umask(0o022)
    try:
        assert verb(out) == 0
    finally:
        os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o755
    for path in out.rglob("*"):
        mode = stat.S_IMODE(path.stat().st_mode)
        assert mode == (0o755 if path.is_dir() else 0o644), (path, oct(mode))


def test_a_crash_temporary_does_not_block_force(tmp_path):
    """A hidden temporary an atomic write left after a crash is ours."""
    texts = ("a: 1\n", "b: 2\n")
    out = cp.prepare_folder(tmp_path / "c", texts, resume=False, force=False)
    (out / ".campaign.yaml.k2j3h4").write_text("half")
    cp.prepare_folder(out, texts, resume=False, force=True)
    assert sorted(p.name for p in out.iterdir()) == [
        cp.MANIFEST, "campaign.yaml", "scenario.yaml"]


def test_an_old_campaign_folder_resumes_but_is_never_forced(tmp_path):
    """A campaign folder from before manifests listed their files."""
    texts = ("a: 1\n", "b: 2\n")
    out = cp.prepare_folder(tmp_path / "c", texts, resume=False, force=False)
    manifest = json.loads((out / cp.MANIFEST).read_text())
    (out / cp.MANIFEST).write_text(json.dumps({
        "kind": "rsdac-drake campaign results", "version": 1,
        "fingerprint": manifest["fingerprint"]}))
    assert cp.prepare_folder(out, texts, resume=True, force=False) == out
    with pytest.raises(cp.CampaignError, match="older rsdac-drake"):
        cp.prepare_folder(out, texts, resume=False, force=True)
    assert (out / "campaign.yaml").is_file()


def test_resume_and_force_exclude_each_other(tmp_path):
    with pytest.raises(folders.OutputFolderError, match="exclude"):
        folders.check_output_folder(tmp_path / "x", True, resume=True)
