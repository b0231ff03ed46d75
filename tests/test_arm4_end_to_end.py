"""The four-joint arm of tests/arm4.py, as a new user writes it (light
wrist, no rotor inertia, a 1 kg tool on the true copy), revolute and with a
prismatic elbow, through the command line's ``run``, ``compare`` and a
two-draw ``campaign`` on a LocalCluster: no traceback, the documented exit
codes (run/compare: 0 when every run finished, 1 when one diverged, and the
status column says which and when), and the prismatic arm's units in both
summaries."""

import json

import pytest

from arm4 import write_arm4, write_arm4_scenario
from dask_cluster import local_client
from markdown_tables import tables
from rsdac_drake.study.cli import main

pytest.importorskip("dask.distributed")

DURATION = 0.5


@pytest.fixture(scope="module")
def scheduler():
    with local_client(1) as client:
        yield client.scheduler.address


def _no_traceback(capsys):
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err, out + err
    return out, err


def _status_column(folder):
    (table,) = tables((folder / "summary.md").read_text(encoding="utf-8"))[:1]
    return table[0], {row[0]: row[1] for row in table[2:]}


@pytest.mark.parametrize("prismatic", [False, True])
def test_the_arm_runs_through_every_verb(tmp_path, capsys, scheduler,
                                         prismatic):
    write_arm4(tmp_path, prismatic=prismatic)
    scenario = write_arm4_scenario(tmp_path, duration=DURATION)

    # run: RDAC alone.
    assert main(["run", str(scenario), "--controller", "rdac", "--out",
                 str(tmp_path / "run")]) == 0
    _no_traceback(capsys)
    assert _status_column(tmp_path / "run")[1] == {"rdac": "finished"}

    # compare: 0 if every run finished, else 1 and the status says so.
    code = main(["compare", str(scenario), "--out", str(tmp_path / "cmp")])
    _no_traceback(capsys)
    metrics = json.loads((tmp_path / "cmp" / "metrics.json").read_text())
    statuses = {label: entry["status"]
                for label, entry in metrics["controllers"].items()}
    assert set(statuses) == {"rdac", "idc"} and statuses["rdac"] == "finished"
    assert code == (0 if set(statuses.values()) == {"finished"} else 1)
    header, column = _status_column(tmp_path / "cmp")
    for label, status in statuses.items():
        entry = metrics["controllers"][label]
        assert column[label] == (
            "finished" if status == "finished" else
            f"{status} at t = {entry['stopped_at']:.4g} s")

    # campaign: two draws (0.3 s) of the true robot's mass scale; it exits
    # with 0 when it ran, its diverged draws counted in summary.md.
    campaign = tmp_path / "camp.yaml"
    campaign.write_text(f"""\
scenario: {scenario.name}
draws: 2
seed: 1
dimensions:
  - {{name: robot.mismatch.mass_scale, range: [0.9, 1.1]}}
controllers: [rdac, idc]
duration: 0.3
""", encoding="utf-8")
    assert main(["campaign", str(campaign), "--out", str(tmp_path / "camp"),
                 "--scheduler", scheduler]) == 0
    _no_traceback(capsys)
    campaign_summary = (tmp_path / "camp" / "summary.md").read_text(
        encoding="utf-8")
    assert "2 finished" in campaign_summary  # rdac's two draws

    position, effort = (("mixed: rad, m", "mixed: N m, N") if prismatic
                        else ("rad", "N m"))
    assert f"RMS ‖e‖ after settling ({position})" in header
    assert f"peak \\|T\\| ({effort})" in header
    assert f"({position})" in campaign_summary
    assert f"({effort})" in campaign_summary
    if prismatic:
        assert "(rad)" not in "".join(header)
        assert "(N m)" not in "".join(header)
        assert "(rad)" not in campaign_summary
