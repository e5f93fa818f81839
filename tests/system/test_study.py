"""Studies through the FMUs: a shipped `--quick` study end to end (CI), and the same study on a
real `dask scheduler` + two `dask worker` processes against a LocalCluster, bit for bit."""

import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ocsim.cli import main
from ocsim.line.study.case_folder import ATTEMPTS_FILE

REPO = Path(__file__).resolve().parents[2]
STATS = ("min", "q1", "median", "q3", "max")


@pytest.fixture(scope="module")
def study_root(tmp_path_factory):
    """scenarios/ and studies/ copied side by side (FMUs are built into root/build/)."""
    root = tmp_path_factory.mktemp("studies")
    shutil.copytree(REPO / "scenarios", root / "scenarios")
    shutil.copytree(REPO / "studies", root / "studies")
    return root


def test_quick_wind_speed_study_end_to_end(study_root, capsys, screenshots):
    out = study_root / "out" / "wind_speed-quick"
    study = study_root / "studies" / "wind_speed.toml"
    t0 = time.perf_counter()
    assert main(["study", str(study), "--quick", "--out", str(out), "--workers", "2"]) == 0
    wall = time.perf_counter() - t0
    text = capsys.readouterr()
    assert "cases run 4 (completed 4, failed 0), skipped as complete 0" in text.out
    table = pd.read_parquet(out / "table.parquet")
    assert list(table.U) == [10.0, 10.0, 20.0, 20.0] and list(table.seed) == [1, 2, 1, 2]
    assert (table.status == "completed").all()
    for _, r in table.iterrows():
        d = out / "cases" / r.case
        summary = json.loads((d / "summary.json").read_text())
        assert r.b_p == summary["displacement_indices"]["b_p"]   # the table is the summary
        m = summary["midspan_displacement"]["5"]
        assert r["midspan5.lateral.std"] == m["lateral"]["std"]
        for comp in ("lateral", "vertical"):
            vals = [m[comp][k] for k in STATS]
            assert vals == sorted(vals)
        manifest = json.loads((d / "manifest.json").read_text())
        assert manifest["status"] == "completed" and manifest["sim_time_s"] == pytest.approx(8.0)
        assert manifest["title"].endswith(f"U = {r.U:g} m/s, seed {r.seed}")
        assert "#   instances.wind.parameters.mean_speed = " in manifest["scenario"]
    # the wind effect the seed shows (Fig. 7): every U = 20 m/s run moves more than every 10 m/s
    assert table[table.U == 20.0].b_g.min() > table[table.U == 10.0].b_g.max()
    agg = pd.read_csv(out / "aggregates.csv")
    assert list(agg.n) == [2, 2]
    x = table[table.U == 20.0].b_g.to_numpy()
    assert agg["b_g.mean"].iloc[1] == pytest.approx(x.mean(), rel=1e-12)
    assert agg["b_g.ci95"].iloc[1] == pytest.approx(12.706204736 * x.std(ddof=1) / math.sqrt(2),
                                                    rel=1e-8)
    # the same folder from Python: table and aggregates as DataFrames, the cases as runs
    import ocsim

    opened = ocsim.open_study(out)
    pd.testing.assert_frame_equal(opened.table, table)
    pd.testing.assert_frame_equal(opened.aggregates, pd.read_parquet(out / "aggregates.parquet"))
    assert sorted(opened.cases) == sorted(table.case) == opened.case_ids
    first = opened.case(table.case.iloc[0])
    assert first.summary["displacement_indices"]["b_p"] == table.b_p.iloc[0]
    assert first.to_xarray(["catenary.midspan_cw_dy"])["catenary.midspan_cw_dy"].shape[0] == \
        round(first.manifest["stop_time"] / first.manifest["output_interval"]) + 1
    plots = sorted(p.name for p in (out / "plots").glob("*.png"))
    assert plots == ["b_indices.png", "max_deviation.png", "midspan_boxplots.png",
                     "midspan_spectra.png", "midspan_time_history.png"]
    assert all((out / "plots" / p).stat().st_size > 20_000 for p in plots)
    # index.html: every figure with the seed's claims from the study file and our verdict
    # (U = 20 moves the wire more than U = 10 in every seed, above: b_g agrees), the case runs
    # linked; in headless Chromium every figure loads and nothing is wider than the window
    import browser

    page = (out / "index.html").read_text()
    assert "Figs 6-8: U = 20 m/s moves the wire much more than 10 m/s" in page
    assert '<span class="verdict in">agrees</span> — b_g, mean over seeds' in page
    found = browser.assert_page_reads(out / "index.html", screenshots / "wind_speed_quick_index.png")
    assert sorted(i["src"] for i in found["images"]) == [f"plots/{p}" for p in plots]
    assert {f"cases/{c}" for c in table.case} <= set(found["links"])
    # a re-run of the finished study executes nothing
    attempts = {c: (out / "cases" / c / ATTEMPTS_FILE).read_text() for c in table.case}
    assert main(["study", str(study), "--quick", "--out", str(out), "--no-plots"]) == 0
    assert "cases run 0 (completed 0, failed 0), skipped as complete 4" in capsys.readouterr().out
    assert attempts == {c: (out / "cases" / c / ATTEMPTS_FILE).read_text() for c in table.case}
    # any case is an ordinary run: reported alone, and re-run alone from its scenario.toml
    case = out / "cases" / table.case.iloc[2]
    assert main(["report", str(case)]) == 0
    assert (case / "plots" / "midspan_spectra.png").is_file()
    again = study_root / "out" / "rerun"
    # Dask starts its workers with one BLAS/OpenMP thread (distributed.nanny.pre-spawn-environ);
    # with the same, the re-run is bit-identical (multi-threaded BLAS sums in another order:
    # measured 1e-13 relative differences)
    one_thread = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                  "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    subprocess.run([sys.executable, "-m", "ocsim.cli", "run", str(case / "scenario.toml"),
                    "--out", str(again), "--quiet"], env=one_thread, check=True,
                   stdout=subprocess.DEVNULL)
    a = json.loads((case / "summary.json").read_text())
    b = json.loads((again / "summary.json").read_text())
    assert a["midspan_displacement"] == b["midspan_displacement"]
    assert a["displacement_indices"] == b["displacement_indices"]
    print(f"quick wind-speed study: {wall:.1f} s wall")


def _wind_only_study(root: Path, title: str, settings: str, speeds: str, seeds: int) -> Path:
    """A study file over `mean_speed` of scenarios/wind_only.toml (``settings``: its [set])."""
    study = root / "studies" / f"{title.replace(' ', '_')}.toml"
    study.write_text(f'''title = "{title}"
scenario = "../scenarios/wind_only.toml"
[set]
{settings}
[[axes]]
name = "U"
parameter = "instances.wind.parameters.mean_speed"
values = {speeds}
[ensemble]
seeds = {seeds}
''')
    return study


def _table(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "table.parquet").drop(columns=["wall_time_s", "worker"])


def test_a_real_dask_cluster_gives_the_local_table_bit_for_bit(study_root, tmp_path):
    study = _wind_only_study(study_root, "cluster check", '"simulation.stop_time" = 3.0',
                             "[10.0, 20.0]", seeds=2)
    local = tmp_path / "local"
    assert main(["study", str(study), "--out", str(local), "--workers", "2", "--no-plots"]) == 0
    # `dask scheduler` / `dask worker` are these modules (run with this interpreter, so the
    # test does not depend on where pip put the `dask` script)
    scheduler_cmd = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    worker_cmd = [sys.executable, "-m", "distributed.cli.dask_worker"]
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    procs = [subprocess.Popen([*scheduler_cmd, "--host", "127.0.0.1",
                               "--port", "0", "--scheduler-file", str(sched_file),
                               "--dashboard-address", ":0"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen(
                [*worker_cmd, address, "--nthreads", "1", "--nworkers", "1",
                 "--dashboard-address", ":0"], env=env,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout=30) as c:
            c.wait_for_workers(2, timeout=60)
        remote = tmp_path / "remote"
        assert main(["study", str(study), "--out", str(remote), "--scheduler", address,
                     "--no-plots"]) == 0
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    a, b = _table(local), _table(remote)
    assert (a.status == "completed").all() and len(a) == 4
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    workers = pd.read_parquet(remote / "table.parquet").worker.unique()
    assert len(workers) == 2     # both cluster workers took cases
    assert np.isfinite(a.b_g).all()


def test_a_case_through_a_dask_worker_is_bit_identical_to_the_same_run_direct(study_root,
                                                                              tmp_path):
    """Determinism across processes: one case (wind only, 1 s, seed 3) run as a study task on
    a Dask worker process (LocalCluster) and the same scenario and seed run directly by
    `ocsim run` in another process give the same results.h5, every signal and the time
    column bit for bit (not only the summary), and the same summary. BLAS at one thread in
    the direct run, as Dask starts its workers (see the quick study test)."""
    from ocsim.cosim.results import read_results

    study = _wind_only_study(study_root, "determinism check",
                             '"simulation.stop_time" = 1.0\n"simulation.seed" = 3', "[25.0]",
                             seeds=1)
    out = tmp_path / "study"
    assert main(["study", str(study), "--out", str(out), "--workers", "1", "--no-plots"]) == 0
    (case,) = [p for p in (out / "cases").iterdir() if p.is_dir()]
    one_thread = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                  "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    direct = tmp_path / "direct"
    subprocess.run([sys.executable, "-m", "ocsim.cli", "run", str(case / "scenario.toml"),
                    "--out", str(direct), "--quiet"], env=one_thread, check=True,
                   stdout=subprocess.DEVNULL)
    a, b = read_results(case / "results.h5"), read_results(direct / "results.h5")
    assert list(a.signals) == list(b.signals) and len(a.signals) > 100
    assert a.time.size == 51 and np.array_equal(a.time, b.time)     # 0..1 s every 0.02 s
    differing = [n for n in a.signals if not np.array_equal(a[n], b[n])]
    assert differing == []
    assert np.ptp(a["wind.wind_vy[28]"]) > 0          # a turbulent record, not constants
    sa = json.loads((case / "summary.json").read_text())
    sb = json.loads((direct / "summary.json").read_text())
    assert {k: v for k, v in sa.items() if "wall" not in k} == \
        {k: v for k, v in sb.items() if "wall" not in k}       # wall times differ


@pytest.mark.slow
def test_quick_pantograph_study_with_its_no_wind_baseline(study_root, capsys):
    """The seed §6.1 study's quick variant: contact force through the FMUs at two angles, the
    no-wind baseline beside them (about 1 min on 2 cores)."""
    out = study_root / "out" / "pantograph_gamma-quick"
    assert main(["study", str(study_root / "studies" / "pantograph_gamma.toml"), "--quick",
                 "--out", str(out)]) == 0
    table = pd.read_parquet(out / "table.parquet")
    assert len(table) == 5 and (table.status == "completed").all()
    base = table[table.case == "baseline"].iloc[0]
    assert np.isfinite(base["pantograph1.std"])          # evaluated on the quick's span 1
    winds = table[table.case != "baseline"]
    assert np.isfinite(winds["pantograph1.std"]).all()
    # no wind along the track: γ = 0 changes the contact force less than γ = 90° does
    d0 = abs(winds[winds.gamma == 0.0]["pantograph1.std"] - base["pantograph1.std"]).max()
    d90 = abs(winds[winds.gamma == 90.0]["pantograph1.std"] - base["pantograph1.std"]).min()
    assert d0 < d90
    names = {p.name for p in (out / "plots").glob("*.png")}
    assert {"contact_force_std_pantograph1.png", "contact_force_history.png"} <= names
