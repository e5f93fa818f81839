"""A built FMU records a digest of its sources, so a scenario rebuilds a stale FMU."""
import json
import zipfile

from ocsim.line.build import build_fmu, source_digest
from ocsim.line.fmu_files import stale_sources as _stale_sources


def test_digest_is_recorded_and_matches_the_checkout(tmp_path):
    path = build_fmu("wind", tmp_path, {"spans": 1})
    with zipfile.ZipFile(path) as z:
        options = json.loads(z.read("resources/wind_build.json"))
    assert options["source_digest"] == source_digest("wind")
    assert not _stale_sources("wind", options)


def test_other_sources_make_the_fmu_stale():
    assert _stale_sources("wind", {"source_digest": "0" * 64})
    # an FMU that records no digest (built elsewhere) is not judged
    assert not _stale_sources("wind", {})
    # digests differ between FMU kinds (their sources differ)
    assert len({source_digest(k) for k in ("wind", "catenary", "pantograph")}) == 3


def test_wind_check_rebuilds_a_wind_fmu_built_from_other_sources(tmp_path, capsys):
    """`ocsim wind-check` reuses build/fmus/WindField.fmu: one built before the sources changed
    (its recorded digest differs) is rebuilt, not run with another parameter list."""
    import json
    import zipfile

    from ocsim.commands import ensure_fmu
    from ocsim.cosim.fmu_file import describe_fmu

    path = build_fmu("wind", tmp_path, {"spans": 2, "wind_points_per_span": 2})
    stale = tmp_path / "stale.fmu"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(stale, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "resources/wind_build.json":
                options = json.loads(data)
                options["source_digest"] = "0" * 64
                data = json.dumps(options).encode()
            dst.writestr(item, data)
    stale.replace(path)
    assert describe_fmu(path).build_options["source_digest"] == "0" * 64
    assert ensure_fmu("wind", tmp_path, {"spans": 2, "wind_points_per_span": 2}) == path
    assert "building wind FMU into" in capsys.readouterr().err
    assert describe_fmu(path).build_options["source_digest"] == source_digest("wind")


def test_builds_of_one_fmu_at_the_same_time_never_leave_a_partial_file(tmp_path):
    """Two builds of the same FMU into one folder at once (two runs of a fresh checkout, study
    workers): the file at the FMU's path is a whole zip at every moment a reader looks, and
    both builds end with a valid FMU there (each is built aside and renamed onto it)."""
    import threading

    first = build_fmu("wind", tmp_path, {"spans": 1})
    done = threading.Event()
    bad, looks = [], 0

    def read_while_building():
        nonlocal looks
        while not done.is_set():
            try:
                with zipfile.ZipFile(first) as z:
                    broken = z.testzip()
            except (zipfile.BadZipFile, OSError) as exc:
                broken = repr(exc)
            looks += 1
            if broken is not None:
                bad.append(broken)

    reader = threading.Thread(target=read_while_building)
    reader.start()
    paths, errors = [], []

    def build():
        try:
            paths.append(build_fmu("wind", tmp_path, {"spans": 1}))
        except Exception as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    builders = [threading.Thread(target=build) for _ in range(2)]
    for t in builders:
        t.start()
    for t in builders:
        t.join()
    done.set()
    reader.join()
    assert not errors and paths == [first, first]
    assert looks > 10 and bad == []
    with zipfile.ZipFile(first) as z:
        assert z.testzip() is None
    # nothing of the builds is left beside the FMU
    assert sorted(p.name for p in tmp_path.iterdir()) == [first.name]
