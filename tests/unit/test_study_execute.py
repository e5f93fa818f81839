"""Studies on a real Dask LocalCluster with cheap fake cases (tests/study_fakes.py): the table
and its aggregates, a failed case recorded while the study goes on, resume, a worker killed
mid-case."""

import json
import math
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import study_fakes as fakes
from ocsim.line.study.case_folder import ATTEMPTS_FILE, read_case
from ocsim.line.study.execute import execute, plan_study
from ocsim.line.study.spec import load_study

U = [10.0, 20.0, 30.0]
GAMMA = [0.0, 90.0]
SEEDS = 3


def _study(tmp_path, sleep=0.0, limit=1e9, seeds=SEEDS):
    body = f"""
        title = "fake"
        [set]
        "instances.model.parameters.sleep" = {sleep}
        "instances.model.parameters.limit" = {limit}
        [[axes]]
        name = "U"
        parameter = "instances.model.parameters.mean_speed"
        values = {U}
        [[axes]]
        name = "gamma"
        parameter = "instances.model.parameters.deflection_angle"
        values = {GAMMA}
        [ensemble]
        seeds = {seeds}
        """
    return load_study(fakes.write_study(tmp_path / "s", body))


def _attempts(plan):
    return {pc.case.id: len((pc.dir / ATTEMPTS_FILE).read_text().splitlines())
            for pc in plan.cases}


def test_study_table_aggregates_failed_case_and_resume(tmp_path, capsys):
    out = tmp_path / "out"
    study = _study(tmp_path, limit=25.0)   # U = 30 m/s fails: a model failure of those cases
    plan = plan_study(study, out, describe=fakes.describe)
    counts = execute(plan, workers=2, runner=fakes.RUNNER)
    n = len(U) * len(GAMMA) * SEEDS
    assert counts == {"run": n, "skipped": 0, "completed": n - len(GAMMA) * SEEDS,
                      "failed": len(GAMMA) * SEEDS}
    # stderr is not a terminal here: one line per case with the ETA
    lines = [x for x in capsys.readouterr().err.splitlines() if x.startswith("[")]
    assert len(lines) == n and lines[-1].startswith(f"[{n}/{n}] case ") and "ETA 0:00" in lines[-1]

    table = pd.read_csv(out / "table.csv")
    pq = pd.read_parquet(out / "table.parquet")   # the same table, bit for bit
    assert list(pq.columns) == list(table.columns)
    assert np.array_equal(pq["pantograph1.std"].to_numpy(float),
                          table["pantograph1.std"].to_numpy(float), equal_nan=True)
    assert len(table) == n
    ok = table[table.status == "completed"]
    for _, r in ok.iterrows():   # every value is the case's own, bit for bit
        assert r["pantograph1.std"] == fakes.sigma(r.U, r.gamma, r.seed)
    failed = table[table.status == "failed"]
    assert set(failed.U) == {30.0}
    assert failed.message.str.contains(r"`mean_speed` = 30.0 exceeds `limit` = 25.0").all()

    agg = pd.read_csv(out / "aggregates.csv")
    assert len(agg) == (len(U) - 1) * len(GAMMA)     # no aggregate of a point without a run
    for _, a in agg.iterrows():
        x = np.array([fakes.sigma(a.U, a.gamma, s) for s in range(1, SEEDS + 1)])
        assert a.n == SEEDS
        assert a["pantograph1.std.mean"] == pytest.approx(x.mean(), rel=1e-14)
        assert a["pantograph1.std.std"] == pytest.approx(x.std(ddof=1), rel=1e-12)
        half = stats.t.ppf(0.975, SEEDS - 1) * x.std(ddof=1) / math.sqrt(SEEDS)
        assert a["pantograph1.std.ci95"] == pytest.approx(half, rel=1e-12)

    # re-run: the completed cases are skipped, the failed ones run again
    plan2 = plan_study(_study(tmp_path, limit=25.0), out, describe=fakes.describe)
    assert len(plan2.to_run) == len(GAMMA) * SEEDS
    # with the limit lifted they complete; nothing completed before is run again
    plan3 = plan_study(_study(tmp_path, limit=1e9), out, describe=fakes.describe)
    assert len(plan3.to_run) == n   # a changed [set] is another digest: every case re-runs ...
    replaced = sorted(p.name for p in (out / "cases").iterdir() if ".replaced-" in p.name)
    assert replaced == []            # ... but only when executed are old runs moved aside
    counts = execute(plan3, workers=2, runner=fakes.RUNNER, progress=False)
    assert counts["completed"] == n
    replaced = [p for p in (out / "cases").iterdir() if ".replaced-" in p.name]
    assert len(replaced) == n - len(GAMMA) * SEEDS   # the completed runs of the old digest kept
    assert all((p / "summary.json").is_file() for p in replaced)
    plan4 = plan_study(_study(tmp_path, limit=1e9), out, describe=fakes.describe)
    assert plan4.to_run == []
    before = _attempts(plan4)
    assert execute(plan4, workers=2, runner=fakes.RUNNER) == {"run": 0, "skipped": n,
                                                                "completed": 0, "failed": 0}
    assert _attempts(plan4) == before


def test_a_worker_killed_mid_case_loses_nothing(tmp_path):
    """kill -9 of the worker process running a case: the case is retried on a worker, every
    completed case stays completed and is run once, the table is complete."""
    out = tmp_path / "out"
    plan = plan_study(_study(tmp_path, sleep=1.5, seeds=1), out, describe=fakes.describe)
    n = len(plan.cases)
    result = {}

    def go():
        result["counts"] = execute(plan, workers=2, runner=fakes.RUNNER, progress=False)

    th = threading.Thread(target=go)
    th.start()
    killed = None
    deadline = time.monotonic() + 60
    while killed is None and time.monotonic() < deadline:   # the first case seen running
        for pc in plan.cases:
            info = read_case(pc.dir)
            if info and info.get("status") == "running" and (pc.dir / ATTEMPTS_FILE).exists():
                time.sleep(0.3)                               # mid-case
                os.kill(info["worker"]["pid"], signal.SIGKILL)
                killed = pc.case.id
                break
        time.sleep(0.05)
    th.join(timeout=120)
    assert killed is not None and not th.is_alive()
    assert result["counts"]["completed"] == n and result["counts"]["failed"] == 0
    attempts = _attempts(plan)
    assert attempts[killed] == 2
    assert all(a == 1 for cid, a in attempts.items() if cid != killed)
    table = pd.read_parquet(out / "table.parquet")
    assert len(table) == n and (table.status == "completed").all()
    for _, r in table.iterrows():
        assert r["pantograph1.std"] == fakes.sigma(r.U, r.gamma, r.seed)
    assert json.loads((plan.cases[0].dir / "case.json").read_text())["status"] == "completed"


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_stops_the_workers_keeps_finished_cases_and_says_how_to_resume(tmp_path, signum):
    """SIGINT to the whole process group, as a terminal's Ctrl-C sends it; SIGTERM to the
    study's process, as a batch system stops a job. The study starts with SIGINT at its
    default, as from a terminal, whatever this test process inherited (a background job of a
    script inherits SIG_IGN, and a study started so keeps ignoring Ctrl-C)."""
    import subprocess
    import sys

    def from_a_terminal():
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(Path(fakes.__file__).parent), os.environ.get("PYTHONPATH", "")])}
    p = subprocess.Popen([sys.executable, fakes.__file__, str(tmp_path)], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True, preexec_fn=from_a_terminal)
    cases = tmp_path / "out" / "cases"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:   # interrupt once two cases are done
        done = [d for d in cases.glob("*") if (read_case(d) or {}).get("status") == "completed"]
        if len(done) >= 2:
            break
        time.sleep(0.1)
    if signum == signal.SIGINT:
        os.killpg(p.pid, signum)
    else:
        os.kill(p.pid, signum)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 128 + signum
    assert ("interrupted: " if signum == signal.SIGINT else "interrupted by SIGTERM: ") in err and "the local workers were stopped. Resume with the same " \
                                      "command" in err
    statuses = [read_case(d)["status"] for d in sorted(cases.iterdir())]
    assert 2 <= statuses.count("completed") < len(statuses)
    table = pd.read_csv(tmp_path / "out" / "table.csv")
    assert sorted(table.status) == sorted(statuses)
    # no worker process is left
    pids = {read_case(d)["worker"]["pid"] for d in cases.iterdir() if read_case(d)["worker"]}
    time.sleep(1.0)
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_the_table_is_written_as_cases_land_at_most_every_interval_and_whole_at_the_end(
        tmp_path, monkeypatch):
    """With an interval longer than the study, the table is written twice (before the first
    case and after the last) and holds every case; with 0, once more per case."""
    import ocsim.line.study.execute as ex

    writes = []
    real = ex.write_table

    def counted(rows, axis_names, out):
        writes.append(sum(r["status"] == "completed" for r in rows))
        return real(rows, axis_names, out)

    monkeypatch.setattr(ex, "write_table", counted)
    n = len(U) * len(GAMMA) * 1
    for interval, expected in ((1e9, 2), (0.0, 2 + n)):
        monkeypatch.setattr(ex, "TABLE_INTERVAL_S", interval)
        writes.clear()
        plan = plan_study(_study(tmp_path / f"i{interval}", seeds=1), tmp_path / f"o{interval}",
                          describe=fakes.describe)
        assert execute(plan, workers=2, runner=fakes.RUNNER, progress=False)["completed"] == n
        assert len(writes) == expected and writes[0] == 0 and writes[-1] == n, (interval, writes)
        table = pd.read_csv(tmp_path / f"o{interval}" / "table.csv")
        assert len(table) == n and set(table.status) == {"completed"}


def test_a_case_that_kills_its_worker_every_time_is_recorded_failed_and_the_study_goes_on(
        tmp_path):
    """A case whose process dies at every try (a segfault inside an FMU): after Dask's allowed
    failures it is recorded as failed with the reason; every other case completes."""
    body = """
        [set]
        "instances.model.parameters.crash_at" = 20.0
        [[axes]]
        name = "U"
        parameter = "instances.model.parameters.mean_speed"
        values = [10.0, 20.0, 30.0]
        """
    study = load_study(fakes.write_study(tmp_path / "s", body))
    plan = plan_study(study, tmp_path / "out", describe=fakes.describe)
    counts = execute(plan, workers=2, runner=fakes.RUNNER, progress=False)
    assert counts == {"run": 3, "skipped": 0, "completed": 2, "failed": 1}
    table = pd.read_csv(tmp_path / "out" / "table.csv").set_index("U")
    assert list(table.status) == ["completed", "failed", "completed"]
    assert "KilledWorker" in table.message[20.0] and "died repeatedly" in table.message[20.0]
    import dask
    import distributed  # noqa: F401 -- registers the distributed config

    allowed = dask.config.get("distributed.scheduler.allowed-failures")
    assert _attempts(plan)[plan.cases[1].case.id] == allowed + 1
    # the completed cases were executed once, though the dying workers had held their results
    assert [_attempts(plan)[pc.case.id] for pc in (plan.cases[0], plan.cases[2])] == [1, 1]


def test_plots_of_two_series_with_baseline_and_seed_values(tmp_path):
    """σ and b indices against γ, one curve per U, the baseline level and the seed's values
    (fake cases: the summary quantities without time series, so only these two plots)."""
    from ocsim.line.study.plots import study_plots

    body = """
        title = "fake σ study"
        [[axes]]
        name = "gamma"
        parameter = "instances.model.parameters.deflection_angle"
        unit = "deg"
        values = [0.0, 45.0, 90.0]
        [[axes]]
        name = "U"
        parameter = "instances.model.parameters.mean_speed"
        unit = "m/s"
        values = [10.0, 20.0]
        [ensemble]
        seeds = 3
        [baseline]
        scenario = "base.toml"
        label = "no wind"
        [[seed_values]]
        quantity = "pantograph1.std"
        value = 29.06
        baseline = true
        label = "seed, no wind"
        [[seed_values]]
        quantity = "pantograph1.std"
        value = 29.4
        at = { gamma = 0.0, U = 10.0 }
        [[claims]]
        figure = "contact_force_std_pantograph1"
        seed = "Fig 18: σ grows with γ <at U = 10 & 20>"
        quantity = "pantograph1.std"
        trend = "increasing"
        [[claims]]
        figure = "midspan_boxplots"
        seed = "a figure these fake cases cannot draw"
        """
    plan = plan_study(load_study(fakes.write_study(tmp_path / "s", body)), tmp_path / "out",
                      describe=fakes.describe)
    assert execute(plan, workers=2, runner=fakes.RUNNER, progress=False)["completed"] == 19
    written = study_plots(plan)
    assert sorted(p.name for p in written) == ["b_indices.png", "contact_force_std_pantograph1.png"]
    assert all(p.stat().st_size > 20_000 for p in written)
    table = pd.read_csv(tmp_path / "out" / "table.csv")
    assert table.loc[table.case == "baseline", "status"].item() == "completed"
    # index.html: the claim beside its figure, judged from the aggregates as recomputed here
    from ocsim.line.study.page import write_study_page

    page = write_study_page(plan, written).read_text()
    done = table[table.case != "baseline"]
    means = done.groupby(["U", "gamma"])["pantograph1.std"].mean()
    rising = all((means[u].diff().dropna() > 0).all() for u in (10.0, 20.0))
    verdict = "agrees" if rising else "disagrees"
    assert f'<span class="verdict {"in" if rising else "out"}">{verdict}' in page or (
        rising and "agrees, within the 95 % CIs" in page)
    assert "σ grows with γ &lt;at U = 10 &amp; 20&gt;" in page             # escaped
    assert page.index("Fig 18") < page.index('src="plots/contact_force_std_pantograph1.png"')
    assert "Claims about figures this study did not draw" in page
    assert page.count('href="cases/') == 19 and "<script" not in page


def _page_faults_of_a_step_like_burst():
    """Minor page faults of 2 000 bursts of ten 96 kB arrays allocated and freed (a catenary
    step's temporaries), in the calling process."""
    import resource

    r0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(2000):
        a = [np.ones(12006) for _ in range(10)]
        del a
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - r0


def test_study_workers_keep_freed_pages_that_dasks_trim_threshold_gives_back():
    """Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_ = 65536: every burst of freed
    state arrays goes back to the kernel and faults in again (≈ 25 faults per array). A study's
    client (`--scheduler` here, on such a cluster) sets the workers' trim threshold, after
    which the same bursts fault (almost) never."""
    import logging

    from distributed import Client, LocalCluster

    from ocsim.line.study.execute import _close, connect

    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    try:
        with Client(cluster) as plain:
            assert set(plain.run(os.environ.get, "MALLOC_TRIM_THRESHOLD_").values()) == {"65536"}
            (before,) = plain.run(_page_faults_of_a_step_like_burst).values()
        client, _ = connect(cluster.scheduler_address, None)
        try:
            (after,) = client.run(_page_faults_of_a_step_like_burst).values()
        finally:
            _close(client, None)
    finally:
        cluster.close()
    assert before > 2000 * 10 * 10, before       # ≥ 10 of a 96 kB array's 24 pages, each time
    assert after < 2000, after                   # less than one fault per burst


def _quiet_settings():
    import dask

    from ocsim.line.study.execute import QUIET_DASK

    return {k: dask.config.get(k) for k in QUIET_DASK}


def _blocked_cpu(seconds):
    """[core-s] this worker process's CPU time over a task blocked ``seconds`` in a subprocess
    (an `ocsim aero` case waiting for its solver) — measured by the caller around it."""
    import subprocess

    subprocess.run(["sleep", f"{seconds:g}"], check=True)
    return os.getpid()


def test_the_local_cluster_runs_without_the_profiler_and_with_slow_ticks():
    """ocsim's LocalCluster: every worker has QUIET_DASK (no profiler; ticks, system and memory
    monitors every 1, 5, 5 s), the client's process keeps Dask's defaults, and two workers
    blocked 5 s each take less CPU than with Dask's defaults (measured beside each other)."""
    import dask
    import logging

    from distributed import Client, LocalCluster

    from ocsim.line.study.execute import QUIET_DASK, _close, connect

    def cpu(pid):
        with open(f"/proc/{pid}/stat") as fh:
            f = fh.read().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")

    def idle_cost(client):
        pids = list(client.run(os.getpid).values())
        c0 = [cpu(p) for p in pids]
        client.gather([client.submit(_blocked_cpu, 5, pure=False) for _ in pids])
        return sum(cpu(p) - c for p, c in zip(pids, c0))

    client, cluster = connect(None, 2)
    try:
        assert all(v == QUIET_DASK for v in client.run(_quiet_settings).values())
        quiet = idle_cost(client)
    finally:
        _close(client, cluster)
    assert dask.config.get("distributed.worker.profile.enabled") is True     # not leaked
    plain = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                         dashboard_address=":0", silence_logs=logging.ERROR)
    try:
        with Client(plain) as c:
            default = idle_cost(c)
    finally:
        plain.close()
    assert quiet < 0.5 * default, (quiet, default)
