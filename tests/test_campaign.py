"""Campaigns (rsdac_drake.study.campaign): strict files, sampling, a real Dask
LocalCluster on 127.0.0.1 (1 and 2 workers, a killed worker, an interrupted
client and --resume), diagram reuse, fault rows and the CLI verb.

The campaigns are tiny (a few draws of 0.3 s on the two-link arm) so the
file stays cheap; every wait on the cluster is bounded."""

import dataclasses
import os
import signal
import textwrap

import numpy as np
import pytest

from markdown_tables import check_table, tables
from rsdac_drake.study import campaign as cp
from rsdac_drake.study.campaign_worker import STATS, run_task
from rsdac_drake.sim.closed_loop import simulate_closed_loop
from rsdac_drake.analysis.metrics import rms_error
from rsdac_drake.sim.robots import Mismatch
from rsdac_drake.study.scenarios import (make_scenario_controller, make_trajectory,
                                   make_uncertainty)

distributed = pytest.importorskip("dask.distributed")

TIMEOUT = 300.0  # s per campaign: a hung cluster fails the test

TINY = """\
description: tiny test campaign
scenario: two_link_xi_boundary_layer
draws: 6
seed: 3
dimensions:
  - {name: robot.mismatch.mass_scale, range: [0.8, 1.2]}
  - {name: robot.mismatch.payload_mass, range: [0.0, 0.5]}
  - {name: gains.xi_alpha, choices: [0.05, 0.1]}
controllers: [rdac, idc]
duration: 0.3
settle_time: 0.1
"""


def _write(folder, text, name="c.yaml"):
    path = folder / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def _stable(frame):
    return frame.drop(columns=list(cp.VOLATILE_COLUMNS))


@pytest.fixture(scope="module")
def reference(client2, tmp_path_factory):
    """The tiny campaign, run once on the 2-worker cluster."""
    folder = tmp_path_factory.mktemp("campaign")
    campaign, scenario = cp.load_campaign(_write(folder, TINY))
    frame = cp.run_campaign(campaign, scenario, folder / "out",
                            client=client2, timeout=TIMEOUT)
    return campaign, scenario, frame, folder / "out"


# ---- files ---------------------------------------------------------------------
BAD = [
    ("draws: 0", "'draws' must be a whole number > 0"),
    ("draws: -4", "'draws' must be a whole number > 0"),
    ("sampler: halton", "'sampler' must be one of sobol, lhs, random"),
    ("dimensions:\n  - {name: gains.mu, range: [5.0, 2.0]}", "lo > hi"),
    ("dimensions:\n  - {name: gains.nu, range: [1.0, 2.0]}",
     "unknown dimension: 'gains.nu'"),
    ("dimensions:\n  - {name: robot.mismatch.mass, range: [1.0, 2.0]}",
     "unknown dimension: robot.mismatch has the keys"),
    ("dimensions:\n  - {name: 'uncertainty.sinusoids[0].amplitude', "
     "range: [0.0, 2.0]}", "the base scenario cannot vary [0]"),
    ("dimensions:\n  - {name: uncertainty.random.std, range: [0.0, 2.0]}",
     "the base scenario has no 'uncertainty.random' to vary"),
    ("dimensions:\n  - {name: 'robot.mismatch.mass_scale[link9]', "
     "range: [0.7, 1.3]}", "one link name of the true model"),
    ("dimensions:\n  - {name: 'uncertainty.friction.viscous[2]', "
     "range: [0.0, 1.0]}", "joint 2 does not exist; the robot has joints "
     "0..1 (counted from 0) or by name: joint1, joint2"),
    ("dimensions:\n  - {name: robot.mismatch.com_offset, range: [0.0, 1.0]}",
     "is a 3-vector: name an axis"),
    ("dimensions:\n  - {name: gains.mu, range: [-1.0, 2.0]}",
     "the value -1 is not valid for the scenario: 'gains.mu' must be a "
     "finite number > 0"),
    ("dimensions:\n  - {name: gains.mu}", "give either 'range"),
    ("dimensions:\n  - {name: gains.mu, rnage: [1.0, 2.0]}",
     "unknown key 'dimensions[0].rnage' (Dimension)"),
    ("controllers: [rdac, pd]", "'controllers' names pd, not in the base"),
    ("scenario: nowhere_scenario", "no scenario named 'nowhere_scenario'"),
    ("drwas: 3", "unknown key 'drwas' (Campaign)"),
    ("log_period: -0.01",
     "'log_period' must be a finite number >= 0; got -0.01"),
    ("dimensions:\n  - {name: simulator.acuracy, range: [1e-5, 1e-3]}",
     "'simulator.acuracy' is not a key of SimulatorConfig; valid keys: "
     "integration_scheme, max_step_size, accuracy"),
    ("dimensions:\n  - {name: simulator.integration_scheme, choices: [1]}",
     "'simulator.integration_scheme' is not a number"),
    # A scenario with events: refused, not run without them.
    ("scenario: two_link_events", "has events (Payload"),
]


@pytest.mark.parametrize("change, message", BAD)
def test_bad_campaign_files_get_clear_errors(tmp_path, change, message):
    key = change.split(":")[0]
    lines = [line for line in TINY.splitlines() if not line.startswith(key)
             and not (key == "dimensions" and line.startswith("  - "))]
    path = _write(tmp_path, "\n".join(lines) + "\n" + change + "\n")
    with pytest.raises(cp.CampaignError) as error:
        cp.load_campaign(path)
    assert message in str(error.value), str(error.value)
    assert str(path) in str(error.value)


def test_shipped_campaigns_load():
    names = sorted(p.stem for p in cp.campaigns_path().glob("*.yaml")
                   if not p.stem.endswith("_scenario"))
    assert {"iiwa14_box", "two_link_gain_sweep"} <= set(names)
    for name in names:
        campaign, scenario = cp.load_campaign(name)
        assert campaign.draws > 0 and scenario.controllers
        assert scenario.log_period == campaign.log_period == 0.01


# ---- sampling --------------------------------------------------------------------
def _campaign(sampler, draws, dims, seed=5):
    return cp.Campaign(scenario="x", draws=draws, seed=seed, sampler=sampler,
                       dimensions=dims)


def test_sampled_values_cover_ranges_and_sobol_is_balanced():
    dims = [cp.Dimension(name="a", range=[2.0, 6.0]),
            cp.Dimension(name="b", range=[-1.0, 0.0]),
            cp.Dimension(name="c", choices=[0.1, 0.2, 0.3, 0.4]),
            cp.Dimension(name="d", range=[1e-3, 1e-1], log=True)]
    n = 64
    for sampler in cp.SAMPLERS:
        values = cp.draw_values(_campaign(sampler, n, dims))
        assert len(values) == n
        a = np.array([v["a"] for v in values])
        b = np.array([v["b"] for v in values])
        d = np.array([v["d"] for v in values])
        assert a.min() >= 2.0 and a.max() <= 6.0
        assert a.min() < 2.0 + 4.0 * 0.1 and a.max() > 6.0 - 4.0 * 0.1
        assert b.min() >= -1.0 and b.max() <= 0.0
        assert 1e-3 <= d.min() < 2e-3 and 5e-2 < d.max() <= 1e-1
        assert {v["c"] for v in values} == {0.1, 0.2, 0.3, 0.4}
    units = cp.unit_samples(_campaign("sobol", n, dims))
    # One point in each of the 64 equal bins of every coordinate ...
    for j in range(units.shape[1]):
        counts = np.bincount((units[:, j] * n).astype(int), minlength=n)
        assert np.all(counts == 1)
    # ... and in every elementary box 2^-a x 2^-b (a + b = 6) of the first
    # two coordinates (a (0, 6, 2)-net), so the choices are balanced too.
    for a_bits in range(7):
        cells = (np.floor(units[:, 0] * 2 ** a_bits) * 2 ** (6 - a_bits)
                 + np.floor(units[:, 1] * 2 ** (6 - a_bits)))
        assert np.all(np.bincount(cells.astype(int), minlength=n) == 1)
    choices = [v["c"] for v in cp.draw_values(_campaign("sobol", n, dims))]
    assert all(choices.count(c) == n // 4 for c in (0.1, 0.2, 0.3, 0.4))
    lhs = cp.unit_samples(_campaign("lhs", n, dims))
    for j in range(lhs.shape[1]):
        assert np.all(np.bincount((lhs[:, j] * n).astype(int),
                                  minlength=n) == 1)


def test_draw_i_depends_only_on_seed_and_i():
    dims = [cp.Dimension(name="a", range=[0.0, 1.0]),
            cp.Dimension(name="b", range=[0.0, 1.0])]
    for sampler in ("sobol", "random"):
        short = cp.unit_samples(_campaign(sampler, 8, dims))
        long = cp.unit_samples(_campaign(sampler, 32, dims))
        assert np.array_equal(short, long[:8])
        other = cp.unit_samples(_campaign(sampler, 8, dims, seed=6))
        assert not np.allclose(short, other)


# ---- one task, in this process ----------------------------------------------------
def _tasks(tmp_path, text=TINY):
    campaign, scenario = cp.load_campaign(_write(tmp_path, text))
    return campaign, scenario, cp.make_tasks(campaign, scenario,
                                             cp.draw_values(campaign))


def test_reused_diagram_equals_fresh_build_and_simulate_closed_loop(tmp_path):
    campaign, scenario, tasks = _tasks(tmp_path)
    rdac = [t for t in tasks if t["controller"] == "rdac"]
    # Draws 0 and 2 share the structural values (xi_alpha); find a pair.
    first = rdac[0]
    same = next(t for t in rdac[1:] if t["values"]["gains.xi_alpha"]
                == first["values"]["gains.xi_alpha"])
    run_task(first)
    before = dict(STATS)
    reused = run_task(same)
    assert STATS["reused"] == before["reused"] + 1
    fresh = run_task(dict(same, reuse=False))
    assert STATS["built"] == before["built"] + 1
    for key in reused:
        if key not in cp.VOLATILE_COLUMNS:
            assert reused[key] == fresh[key] or (
                reused[key] != reused[key] and fresh[key] != fresh[key]), key
    assert reused["status"] == "ok", reused
    # The same draw through simulate_closed_loop with the equivalent
    # Mismatch (payload built with the draw's own mass, not set on a
    # context): the same run up to the integrator's rounding.
    values = same["values"]
    sc = scenario
    mismatch = Mismatch(mass_scale=values["robot.mismatch.mass_scale"],
                        payload_mass=values["robot.mismatch.payload_mass"])
    config = sc.controllers[0]
    params = sc.gains.to_params()
    params = type(params)(**{**params.__dict__,
                             "xi_alpha": values["gains.xi_alpha"]})
    from rsdac_drake.sim.robots import load_plant
    nominal = load_plant(sc.robot.nominal_model)
    trajectory = make_trajectory(sc, 2)
    controller = make_scenario_controller(config, nominal, params,
                                          trajectory,
                                          trajectory.eval(0.0)[0],
                                          sc.duration)
    log = simulate_closed_loop(
        sc.robot.true_model, controller, trajectory, duration=sc.duration,
        uncertainty=make_uncertainty(sc, 2),
        initial_error=np.asarray(sc.initial_error),
        simulator_config=sc.simulator, log_period=sc.log_period,
        mismatch=mismatch, error_cap=sc.error_cap)
    direct = rms_error(log.t, log.e, min(sc.settle_time, log.t[-1]))
    assert direct == pytest.approx(reused["rms_error"], rel=1e-6)
    assert direct != pytest.approx(
        run_task(first)["rms_error"], rel=1e-3)  # the draw matters


def test_faults_are_rows_with_reasons(tmp_path):
    text = TINY.replace(
        "  - {name: gains.xi_alpha, choices: [0.05, 0.1]}\n",
        "  - {name: error_cap, choices: [0.01, 3.0]}\n")
    campaign, scenario, tasks = _tasks(tmp_path, text)
    rows = [run_task(t) for t in tasks]
    diverged = [r for r in rows if r["error_cap"] == 0.01]
    assert diverged and all(r["status"] == "diverged" and r["diverged"]
                            and "exceeded the cap" in r["reason"]
                            for r in diverged)
    assert all(r["status"] == "ok" for r in rows if r["error_cap"] == 3.0)
    slow = run_task(dict(tasks[0], time_limit=1e-4))
    assert slow["status"] == "timeout" and "draw_time_limit" in \
        slow["reason"] and slow["simulated_time"] < 0.3
    broken = run_task(dict(tasks[0], controller="nobody"))
    assert broken["status"] == "error" and broken["reason"]
    assert broken["draw"] == tasks[0]["draw"]
    # The summary counts them; a draw where both diverged has an
    # undefined ratio (NaN, counted), the others a number.
    from rsdac_drake.study.campaign_report import ratios, summary_markdown
    frame = cp.make_table(campaign, rows, ["rdac", "idc"])
    summary = summary_markdown(campaign, scenario, frame)
    n_div = sum(1 for r in rows if r["controller"] == "rdac"
                and r["status"] == "diverged")
    assert f"| rdac | {campaign.draws} | {campaign.draws - n_div} | " \
        f"{n_div} | 0 | 0 |" in summary
    per_draw = ratios(frame, "rdac", "idc")
    assert set(per_draw.index) == {r["draw"] for r in rows}
    both = {r["draw"] for r in rows if r["error_cap"] == 0.01}
    assert set(per_draw.index[per_draw["rms_ratio"].isna()]) == both


def test_progress_bar_shows_draws_rate_and_eta(monkeypatch):
    import io
    import tqdm.std
    clock = [100.0]
    monkeypatch.setattr(tqdm.std, "time", lambda: clock[0])
    stream = io.StringIO()
    bar = cp.CampaignProgress(stream, always=True)
    bar(0, 20, 0.0, 0)  # run_campaign's first call, before any run
    clock[0] += 10.0
    bar(5, 20, 10.0, 5)
    # 5 draws in 10 s: 0.5 draws/s, 15 left: 30 s.
    text = stream.getvalue().split("\r")[-1]
    assert text.startswith("campaign |")
    assert "5/20 draws" in text and "0.50 draws/s" in text
    assert "ETA 00:30" in text
    clock[0] += 30.0
    bar(20, 20, 40.0, 20)
    text = stream.getvalue()
    assert "20/20 draws" in text.split("\r")[-1] and text.endswith("\n")


def test_progress_rate_leaves_out_a_resumed_campaigns_earlier_draws(
        monkeypatch):
    import io
    import tqdm.std
    clock = [0.0]
    monkeypatch.setattr(tqdm.std, "time", lambda: clock[0])
    stream = io.StringIO()
    bar = cp.CampaignProgress(stream, always=True)
    bar(8, 20, 0.0, 0)  # 8 draws were done before --resume
    clock[0] = 4.0
    bar(10, 20, 4.0, 2)
    # 2 new draws in 4 s: 0.5 draws/s, 10 left: 20 s.
    text = stream.getvalue().split("\r")[-1]
    assert "10/20 draws" in text and "0.50 draws/s" in text
    assert "ETA 00:20" in text
    bar.close()


def test_progress_bar_is_silent_off_a_terminal():
    import io
    stream = io.StringIO()  # isatty() is False
    bar = cp.CampaignProgress(stream)
    bar(0, 4, 0.0, 0)
    bar(4, 4, 1.0, 4)
    bar.close()
    assert stream.getvalue() == ""


# ---- on the cluster ---------------------------------------------------------------
def _sigint_disposition():
    import signal
    return signal.getsignal(signal.SIGINT)


def test_local_cluster_takes_a_free_port_and_leaves_ctrl_c_to_the_client():
    import socket
    import warnings
    # Another cluster's dashboard port, held while ours starts.
    holder = socket.socket()
    holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        holder.bind(("127.0.0.1", 8787))
        holder.listen()
    except OSError:  # already held by someone: the same situation
        pass
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            client, cluster = cp.start_client(1)
    finally:
        holder.close()
    try:
        assert not [w for w in caught if "already in use" in str(w.message)]
        http = cluster.scheduler.http_server
        assert http.port != 8787 and http.address == "127.0.0.1"
        client.wait_for_workers(1, timeout=60)
        # The worker processes ignore SIGINT (Ctrl-C is the client's), a
        # worker the nanny restarts too; the client's own handler is back.
        assert set(client.run(_sigint_disposition).values()) == {
            signal.SIG_IGN}
        client.restart()
        assert set(client.run(_sigint_disposition).values()) == {
            signal.SIG_IGN}
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        client.close()
        cluster.close()


def _assert_complete(frame, campaign, order):
    pairs = list(zip(frame["draw"], frame["controller"]))
    assert len(pairs) == len(set(pairs)) == campaign.draws * len(order)
    assert set(frame["draw"]) == set(range(campaign.draws))


def test_reference_folder_and_summary(reference):
    campaign, scenario, frame, out = reference
    _assert_complete(frame, campaign, ["rdac", "idc"])
    assert (frame["status"] == "ok").all()
    for name in ("runs.parquet", "runs.csv", "campaign.yaml",
                 "scenario.yaml", "summary.md", cp.MANIFEST,
                 "rms_distribution.png", "ratio_vs_dimensions.png"):
        assert (out / name).is_file(), name
    assert not (out / "win_map.png").exists()  # three dimensions vary
    import pandas as pd
    per_draw = pd.read_csv(out / "ratios.csv")
    rms = frame.pivot(index="draw", columns="controller",
                      values="rms_error")
    assert np.allclose(per_draw["rms_ratio"],
                       (rms["rdac"] / rms["idc"]).to_numpy(), rtol=1e-12)
    assert cp.read_table(out).equals(frame)
    # Every Markdown table is valid (the reader of test_markdown_tables).
    summary = (out / "summary.md").read_text(encoding="utf-8")
    assert "peak \\|T\\|" in summary
    found = tables(summary)
    assert len(found) == 4
    for table in found:
        check_table(table)
    # Runs again from its own folder, and the resolved files match.
    again, scenario_again = cp.load_campaign(out / "campaign.yaml")
    assert cp._resolved_texts(again, scenario_again) == \
        cp._resolved_texts(campaign, scenario)
    # Certified RDAC rows carry the verdict and the bound.
    rdac = frame[frame["controller"] == "rdac"]
    assert rdac["certificate_holds"].notna().all()
    assert set(rdac["certificate_verdict"]) <= {"holds", "fails",
                                                "not applicable"}
    assert (frame[frame["controller"] == "idc"]["certificate_verdict"]
            == "").all()
    assert (rdac["certificate_e_ball"] > 0).all()


def test_one_and_two_workers_give_identical_tables(reference, tmp_path):
    campaign, scenario, frame, _ = reference
    # The CLI's default path: run_campaign starts its own LocalCluster (one
    # worker process here, on 127.0.0.1) and shuts it down when done.
    one = cp.run_campaign(campaign, scenario, tmp_path / "one", workers=1,
                          timeout=TIMEOUT, report=False)
    assert len(set(one["worker_pid"])) == 1
    assert os.getpid() not in set(one["worker_pid"])
    assert len(set(frame["worker_pid"])) == 2
    assert _stable(one).equals(_stable(frame))


def test_killed_worker_loses_no_draw(reference, client2, tmp_path):
    campaign, scenario, frame, _ = reference
    killed = []

    def kill_one(row):
        if killed:
            return
        processing = client2.processing()
        pids = client2.run(os.getpid)
        busy = [w for w, keys in processing.items() if keys and w in pids]
        victim = busy[0] if busy else next(iter(pids))
        os.kill(pids[victim], signal.SIGKILL)
        killed.append(pids[victim])

    table = cp.run_campaign(campaign, scenario, tmp_path / "k",
                            client=client2, on_row=kill_one,
                            timeout=TIMEOUT, report=False)
    assert killed
    _assert_complete(table, campaign, ["rdac", "idc"])
    assert (table["status"] == "ok").all(), table["reason"].tolist()
    assert _stable(table).equals(_stable(frame))
    client2.wait_for_workers(2, timeout=60)


def test_interrupt_then_resume(reference, client2, tmp_path):
    campaign, scenario, frame, _ = reference
    out = tmp_path / "r"
    seen = []

    def interrupt(row):
        seen.append(row)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        cp.run_campaign(campaign, scenario, out, client=client2,
                        on_row=interrupt, timeout=TIMEOUT, report=False)
    partial = cp.read_table(out)
    assert len(partial) == 3
    with pytest.raises(cp.CampaignError, match="--resume to finish it"):
        cp.run_campaign(campaign, scenario, out, client=client2)
    rerun = []
    table = cp.run_campaign(campaign, scenario, out, client=client2,
                            resume=True, on_row=rerun.append,
                            timeout=TIMEOUT)
    done = set(zip(partial["draw"], partial["controller"]))
    assert len(rerun) == len(frame) - 3
    assert not done & {(r["draw"], r["controller"]) for r in rerun}
    assert _stable(table).equals(_stable(frame))
    # The first three rows are the interrupted run's (not redone).
    merged = table.merge(partial, on=["draw", "controller"],
                         suffixes=("", "_partial"))
    assert (merged["wall_time"] == merged["wall_time_partial"]).all()
    # A resume of another campaign into this folder is refused.
    other = dataclasses.replace(campaign, seed=99)
    with pytest.raises(cp.CampaignError, match="holds a different campaign"):
        cp.run_campaign(other, scenario, out, client=client2, resume=True)


def test_force_replaces_only_campaign_folders(reference, tmp_path):
    campaign, scenario, _, _ = reference
    texts = cp._resolved_texts(campaign, scenario)
    plain = tmp_path / "plain"
    plain.mkdir()
    (plain / "notes.txt").write_text("mine")
    for resume, force in ((False, True), (True, False), (False, False)):
        with pytest.raises(cp.CampaignError,
                           match="not a campaign results folder"):
            cp.prepare_folder(plain, texts, resume=resume, force=force)
    assert (plain / "notes.txt").read_text() == "mine"
    a_file = tmp_path / "file"
    a_file.write_text("x")
    with pytest.raises(cp.CampaignError, match="is not a folder"):
        cp.prepare_folder(a_file, texts, resume=False, force=True)
    done = cp.prepare_folder(tmp_path / "c", texts, resume=False,
                             force=False)
    (done / "runs.csv").write_text("old")  # not listed: the user's
    with pytest.raises(cp.CampaignError, match="did not write"):
        cp.prepare_folder(done, texts, resume=False, force=True)
    assert (done / "runs.csv").read_text() == "old"
    cp.register_files(done, cp.CAMPAIGN_FOLDER, ["runs.csv"])  # now ours
    cp.prepare_folder(done, texts, resume=False, force=True)
    assert not (done / "runs.csv").exists()
    assert (done / cp.MANIFEST).is_file()


def test_cli_campaign_verb_on_an_existing_scheduler(client2, tmp_path,
                                                    capsys):
    from rsdac_drake.study.cli import main
    path = _write(tmp_path, TINY.replace("draws: 6", "draws: 2").replace(
        "  - {name: gains.xi_alpha, choices: [0.05, 0.1]}\n", ""))
    out = tmp_path / "cli"
    address = client2.scheduler.address
    assert main(["campaign", str(path), "--out", str(out), "--scheduler",
                 address]) == 0
    printed = capsys.readouterr().out
    assert "## RDAC / IDC per draw" in printed and (out / "win_map.png") \
        .is_file()
    assert main(["campaign", str(path), "--out", str(out), "--scheduler",
                 address]) == 2
    assert "--resume" in capsys.readouterr().err
    bad = _write(tmp_path, TINY.replace("draws: 6", "draws: 0"), "bad.yaml")
    assert main(["campaign", str(bad)]) == 2
    assert "'draws' must be a whole number > 0" in capsys.readouterr().err
