"""The overhead-line layer on the co-simulation core (:mod:`ocsim.cosim`).

- :mod:`.scenario` — ``[line]`` geometry shared by the FMUs, checks across connected FMUs,
  post-processing defaults, default recorded signals;
- :mod:`.fmu_files`, :mod:`.build` — FMU kinds, build counts, building on demand;
- :mod:`.run` — a scenario run with its summary; :mod:`.summary` — EN 50317 statistics and the
  seed's eq. 16 indices of a run; :mod:`.en50318` — the EN 50318:2002 ranges;
- :mod:`.postprocess` — filter, statistics, spectra, eq. 16, maximum deviation, boxplots;
- :mod:`.estimators` — segment-averaged spectra with standard errors;
- :mod:`.plots` — PNG plots of a run; :mod:`.summary_text` — the run's summary as text tables;
- :mod:`.windcheck` — ``ocsim wind-check``; :mod:`.model_call` — model-side functions in a
  subprocess.
"""
