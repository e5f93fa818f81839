"""Generic co-simulation core (after libcosim: algorithm, slave, observer, execution).

Nothing here knows about catenaries, pantographs or wind; the overhead-line layer
(:mod:`ocsim.line`) builds on it. Modules:

- :mod:`.errors` — ``OrchestratorError`` → ``ScenarioError``, ``SimulationError``, ``CouplingError``;
- :mod:`.variables` — FMI variables, model-description reading, name patterns, "did you mean";
- :mod:`.slave` — the :class:`~.slave.Slave` contract and FMU log books;
- :mod:`.fmpy_slave` — one FMU instance through FMPy;
- :mod:`.algorithm` — connections and exchange, Jacobi, Gauss–Seidel, iterative coupling;
- :mod:`.execution` — initialisation (two-phase parameters), stepping, a run into a folder;
- :mod:`.observers` — recorder and progress;
- :mod:`.results` — HDF5/CSV writers, reading, salvage, the manifest, integrity (a package);
- :mod:`.fmu_file` — model description and build options of an FMU file;
- :mod:`.system` — the generic scenario document: instances, connections, time, record.
"""
