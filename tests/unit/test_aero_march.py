"""`ocsim aero --march` without OpenFOAM: the plan (which neighbour each angle starts from), the
run loop holding a case until its source has finished and starting it from the source's latest
fields, a case not run when its source did not settle, and the CLI's checks."""
import argparse
import json

import pytest

from ocsim.aero import command
from ocsim.aero import case as case_mod
from ocsim.aero.command import _specs, add_parser
from ocsim.aero.march import march_plan


def _args(*argv):
    p = argparse.ArgumentParser()
    add_parser(p.add_subparsers())
    return p.parse_args(["aero", "--mesh-level", "coarse", *argv])


def _plan(*argv):
    _, specs, sources = _specs(_args(*argv))
    return specs, sources


def _angles(specs, sources):
    """{angle: source angle} at the first speed, for reading the plan."""
    by_id = {s.id: s for s in specs}
    return {by_id[k].alpha_deg: by_id[v].alpha_deg for k, v in sources.items()
            if by_id[k].speed == specs[0].speed}


def test_negative_angle_ranges_are_values_not_options():
    """The README's cluster command: ranges starting below 0 reach --angles."""
    args = _args("--angles", "-30:30:2.5", "-90:-40:10", "40:90:10", "--speeds", "10", "20")
    assert args.angles == ["-30:30:2.5", "-90:-40:10", "40:90:10"]
    assert len(command.parse_angles(args.angles)) == 25 + 6 + 6
    with pytest.raises(SystemExit):     # an unknown option is still one
        _args("--angles", "0", "-x")


def test_plan_marches_outward_from_the_angle_nearest_zero():
    specs, sources = _plan("--angles", "-7.5:5:2.5", "--speeds", "20", "--march")
    assert _angles(specs, sources) == {-7.5: -5.0, -5.0: -2.5, -2.5: 0.0, 2.5: 0.0, 5.0: 2.5}
    # the plan leaves every case its own --discard (a case run alone runs plain); the marched
    # ones discard --march-discard when run_all starts them from their source
    assert {s.discard for s in specs} == {30.0}


def test_plan_with_seeds_and_a_second_speed():
    specs, sources = _plan("--angles", "-60", "-10", "0", "10", "50", "60", "--speeds", "20",
                           "10", "--march", "0", "60", "--march-discard", "15")
    # -60 and -10 toward 0; 10 toward 0; 50 toward 60 (nearer), which is a seed
    assert _angles(specs, sources) == {-60.0: -10.0, -10.0: 0.0, 10.0: 0.0, 50.0: 60.0}
    # every angle at 10 m/s starts from the same angle at 20 m/s (the first speed)
    at10 = {s.id: s for s in specs if s.speed == 10.0}
    by_id = {s.id: s for s in specs}
    assert len(at10) == 6
    for sid, s in at10.items():
        src = by_id[sources[sid]]
        assert (src.alpha_deg, src.speed) == (s.alpha_deg, 20.0)


def test_a_seed_between_two_angles_as_near_takes_the_lower():
    specs, sources = _plan("--angles", "-2.5", "2.5", "--march")
    assert _angles(specs, sources) == {2.5: -2.5}


def test_march_refuses_bad_input():
    with pytest.raises(ValueError, match=r"`--march` seed 3 deg is not one of the `--angles` "
                                         r"\(0, 5\)"):
        _plan("--angles", "0", "5", "--march", "3")
    with pytest.raises(ValueError, match="`--march` and `--start-from` exclude each other"):
        _plan("--angles", "0", "5", "--march", "--start-from", "somewhere")
    with pytest.raises(ValueError, match=r"`--march-discard` = 90 D/U must be > 0 and below "
                                         r"`--end-time` = 80 D/U"):
        _plan("--angles", "0", "5", "--march", "--march-discard", "90")
    # without --march: no plan, every case as before
    specs, sources = _plan("--angles", "0", "5")
    assert sources == {} and all(s.start_from is None for s in specs)


def _fake_run(ran, fail=()):
    """A run_case that writes a record and a latest time folder, as a finished case has."""

    def run_case(spec, case_dir):
        case_dir.mkdir(parents=True, exist_ok=True)
        ran.append((spec.alpha_deg, spec.speed, spec.start_from))
        status = "not settled" if spec.alpha_deg in fail else "ok"
        (case_dir / "45").mkdir(exist_ok=True)
        rec = {"id": spec.id, "digest": spec.digest(), "inputs": spec.inputs(),
               "status": status, "message": "", "discard": spec.discard}
        (case_dir / "case.json").write_text(json.dumps(rec))
        return rec

    return run_case


@pytest.mark.parametrize("workers", [1, 2])
def test_run_all_starts_each_case_from_its_finished_neighbour(monkeypatch, tmp_path, workers):
    ran = []
    monkeypatch.setattr(case_mod, "run_case", _fake_run(ran, fail=(-5.0,)))
    if workers == 2:     # the Dask path, on an in-process cluster (the fake run_case is local)
        from distributed import Client, LocalCluster

        from ocsim.line.study import execute

        def connect(scheduler, n):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=False,
                                   dashboard_address=":0")
            return Client(cluster), cluster

        monkeypatch.setattr(execute, "connect", connect)
    specs, sources = _plan("--angles", "-7.5:5:2.5", "--speeds", "20", "10", "--march")
    run_specs, recs = command.run_all(specs, tmp_path, workers=workers, quiet=True,
                                      sources=sources, march_discard=12.0)
    by = {(s.alpha_deg, s.speed): (s, r) for s, r in zip(run_specs, recs)}
    # each case that ran started from its source's latest fields (45 D/U here) and discarded
    # --march-discard; the seed ran plain with its own --discard
    for (a, u), (s, r) in by.items():
        src = sources.get(s.id)
        if src is None:
            assert s.start_from is None and r["status"] == "ok" and r["discard"] == 30.0
        elif r["status"] != "not run":
            assert s.start_from.case_id == src and s.start_from.time == 45.0
            assert r["inputs"]["start_from"]["case"] == src and r["discard"] == 12.0
    # -5 did not settle: -7.5 (which starts from it) and -5 at 10 m/s are not run, with the
    # reason; everything else ran
    for key in ((-7.5, 20.0), (-5.0, 10.0), (-7.5, 10.0)):
        assert by[key][1]["status"] == "not run", key
    assert "its start case a-005.0_u20 did not settle (not settled)" in \
        by[(-7.5, 20.0)][1]["message"]
    assert by[(-5.0, 20.0)][1]["status"] == "not settled"
    ok = {k for k, (_, r) in by.items() if r["status"] == "ok"}
    assert ok == {(a, u) for a in (-2.5, 0.0, 2.5, 5.0) for u in (20.0, 10.0)}
    # the neighbour always finished before the case that starts from it
    if workers == 1:
        order = [(a, u) for a, u, _ in ran]
        assert order.index((2.5, 20.0)) < order.index((5.0, 20.0))
        assert order.index((0.0, 20.0)) < order.index((0.0, 10.0))


def test_a_settled_seed_is_skipped_and_still_releases_its_neighbours(monkeypatch, tmp_path):
    ran = []
    fake = _fake_run(ran)
    specs, sources = _plan("--angles", "0", "2.5", "--speeds", "20", "--march")
    seed = next(s for s in specs if s.alpha_deg == 0.0)
    fake(seed, tmp_path / "cases" / seed.id)        # settled before this run
    ran.clear()

    def run_case(spec, case_dir):
        if spec.id == seed.id:
            return {**json.loads((case_dir / "case.json").read_text()), "skipped": True}
        return fake(spec, case_dir)

    monkeypatch.setattr(case_mod, "run_case", run_case)
    run_specs, recs = command.run_all(specs, tmp_path, workers=1, quiet=True, sources=sources)
    assert [a for a, _, _ in ran] == [2.5] and [r["status"] for r in recs] == ["ok", "ok"]
    assert run_specs[1].start_from.digest == seed.digest()


def test_a_sweep_pruned_to_its_records_goes_on_from_where_it_stopped(monkeypatch, tmp_path,
                                                                     capsys):
    """A sweep's folder carried to another machine with only its records (no fields): the
    settled cases are skipped whatever their start, and the next angle starts plain, with the
    plain discard, since its neighbour has no fields to start from."""
    ran = []
    fake = _fake_run(ran)
    specs, sources = _plan("--angles", "0", "2.5", "5", "--speeds", "20", "--march")
    by = {s.alpha_deg: s for s in specs}
    monkeypatch.setattr(case_mod, "run_case", fake)
    _, first = command.run_all([by[0.0], by[2.5]], tmp_path, workers=1, quiet=True,
                               sources={by[2.5].id: by[0.0].id}, march_discard=10.0)
    assert first[1]["inputs"]["start_from"]["case"] == by[0.0].id     # 2.5 was marched
    for d in (tmp_path / "cases").iterdir():                          # prune to the records
        for t in d.iterdir():
            if t.is_dir():
                t.rmdir()
    for s, av in ((by[0.0], 1.2), (by[2.5], 1.3)):                    # settled records
        path = tmp_path / "cases" / s.id / "case.json"
        rec = json.loads(path.read_text())
        rec.update(status="ok", average={"cd": av, "cl": 0.0, "se_cd": 0.0, "strouhal": 0.2,
                                         "periods": 6}, end_time=80.0)
        path.write_text(json.dumps(rec))
    ran.clear()

    def run_case(spec, case_dir):
        old = case_mod.settled_record(spec, case_mod.read_record(case_dir))
        return {**old, "skipped": True} if old else fake(spec, case_dir)

    monkeypatch.setattr(case_mod, "run_case", run_case)
    run_specs, recs = command.run_all(specs, tmp_path, workers=1, sources=sources,
                                      march_discard=10.0)
    assert [a for a, _, _ in ran] == [5.0]                 # only the new angle ran
    assert [bool(r.get("skipped")) for r in recs] == [True, True, False]
    assert run_specs[2].start_from is None and recs[2]["discard"] == 30.0
    err = capsys.readouterr().err
    assert f"case {by[5.0].id} starts from the uniform inflow (discard 30 D/U): its start " \
           f"case {by[2.5].id} settled, but its folder keeps no fields" in err


def test_a_settled_case_of_another_start_is_the_same_case(tmp_path):
    """run_case skips a folder's settled record that differs from the spec only in its start
    (before it needs OpenFOAM), and still refuses a folder of other inputs."""
    from dataclasses import replace

    from ocsim.aero.start import StartFrom

    (spec,), _ = _plan("--angles", "2.5", "--speeds", "20", "--stop-when-settled")
    marched = replace(spec, start_from=StartFrom("elsewhere", "a+000.0_u20", "0" * 16, 0.0,
                                                 20.0, 45.0, False))
    d = tmp_path / spec.id
    d.mkdir()
    rec = {"id": spec.id, "digest": marched.digest(), "inputs": marched.inputs(),
           "status": "ok", "average": {"cd": 1.3}, "end_time": 50.0,
           "stopped_when_settled": True}
    (d / "case.json").write_text(json.dumps(rec))
    assert marched.digest() != spec.digest()
    out = case_mod.run_case(spec, d)
    assert out["skipped"] and out["average"] == {"cd": 1.3}
    # not settled yet: the other start's folder is not this case's to resume
    (d / "case.json").write_text(json.dumps({**rec, "status": "running"}))
    with pytest.raises(case_mod.CaseConflict, match="holds a case of other inputs"):
        case_mod.run_case(spec, d)
    # another mesh: never the same case
    (other,), _ = _plan("--angles", "2.5", "--speeds", "20", "--wall-size", "0.02")
    (d / "case.json").write_text(json.dumps(rec))
    with pytest.raises(case_mod.CaseConflict):
        case_mod.run_case(other, d)


def _settled(root, spec, cd, cl):
    """A settled case's folder and record, as run_case leaves it."""
    d = root / "cases" / spec.id
    d.mkdir(parents=True, exist_ok=True)
    rec = {"id": spec.id, "digest": spec.digest(), "inputs": spec.inputs(), "status": "ok",
           "message": "", "discard": spec.discard, "mesh_stats": {"cells": 100},
           "end_time": spec.flow.end_time,
           "average": {"cd": cd, "cl": cl, "cm": 0.0, "se_cd": 1e-4, "se_cl": 1e-4,
                       "se_cm": 1e-6, "strouhal": 0.2, "periods": 6, "window": [20.0, 50.0]}}
    (d / "case.json").write_text(json.dumps(rec))
    return rec


def test_a_table_keeps_the_earlier_runs_cases_of_the_same_mesh_and_flow(tmp_path):
    """A sweep computed in pieces: the second run's table holds the first run's angles, not
    those of another mesh; C_D(0°)(U) takes α = 0 at a speed the second run did not plan."""
    from ocsim.aero import foam
    from ocsim.aero.report import write_tables
    from ocsim.aero.table import read_table

    first, _ = _plan("--angles", "-5", "0", "--speeds", "20", "--march")
    for s, cd in zip(first, (1.30, 1.20)):
        _settled(tmp_path, s, cd, 0.1 * s.alpha_deg)
    (at10,), _ = _plan("--angles", "0", "--speeds", "10")
    _settled(tmp_path, at10, 1.25, 0.0)
    (other,), _ = _plan("--angles", "-10", "--speeds", "20", "--wall-size", "0.02")
    _settled(tmp_path, other, 9.9, 9.9)             # another mesh: never in this table
    second, _ = _plan("--angles", "5", "--speeds", "20")
    recs = [_settled(tmp_path, second[0], 1.31, 0.5)]
    paths = write_tables(tmp_path, second[0].profile, second, recs, "ocsim aero (test)",
                         foam.foam_env())
    table = read_table(tmp_path / "contact_ac120_u20.csv")
    assert list(table["alpha_deg"]) == [-5.0, 0.0, 5.0]
    assert list(table["cd"]) == [1.30, 1.20, 1.31]
    text = (tmp_path / "contact_ac120_u20.csv").read_text()
    assert "and 2 settled cases of earlier runs into this folder" in text
    assert "Cases: 3 of 3 settled" in text
    cd_speed = (tmp_path / "contact_ac120_cd_speed.csv").read_text().splitlines()
    assert cd_speed[-2:] == ["10,1.25", "20,1.2"]
    assert tmp_path / "contact_ac120_cd_speed.csv" in paths


def test_tables_only_writes_the_settled_cases_and_names_the_others(tmp_path, capsys):
    """`--tables-only`: the table of a sweep in progress from its records; the cases without a
    settled record are named in the header and the exit code says the table is partial."""
    from ocsim.aero import foam
    from ocsim.aero.table import read_table

    specs, _ = _plan("--angles", "-2.5", "0", "2.5", "--speeds", "20", "--march")
    by = {s.alpha_deg: s for s in specs}
    _settled(tmp_path, by[0.0], 1.38, 0.10)
    _settled(tmp_path, by[2.5], 1.37, 0.07)
    running = tmp_path / "cases" / by[-2.5].id
    running.mkdir()
    (running / "case.json").write_text(json.dumps({"id": by[-2.5].id, "status": "running"}))
    rc = command._tables_only(tmp_path, specs[0].profile, specs, "ocsim aero (test)",
                              foam.foam_env())
    assert rc == 1
    table = read_table(tmp_path / "contact_ac120_u20.csv")
    assert list(table["alpha_deg"]) == [0.0, 2.5] and list(table["cd"]) == [1.38, 1.37]
    text = (tmp_path / "contact_ac120_u20.csv").read_text()
    assert "Cases: 2 of 3 settled" in text and "a-002.5_u20" in text
    assert "2 of 3 cases settled" in capsys.readouterr().err
