"""Studies: sweeps of parameters and ensembles of wind seeds over a scenario, run on Dask.

- :mod:`.spec` — the study file (schema in its docstring) and its checks;
- :mod:`.expansion` — expansion into cases (axes × seeds), case digests, override-path checks;
- :mod:`.case_folder` — one case as an ordinary run folder (client: written out; worker: run);
- :mod:`.execute` — planning (checks, FMUs built once, resume by digest) and execution on a
  Dask LocalCluster or an existing scheduler;
- :mod:`.table` — the study table and its ensemble aggregates (CSV and Parquet);
- :mod:`.plots` — the seed's figures against the swept parameter.
"""
