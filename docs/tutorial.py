# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # ocsim from Python: a run, its contact force, a quick study
#
# This notebook is stored as a plain Python file in the *percent* format of
# [jupytext](https://jupytext.readthedocs.io): open it with `jupytext --to notebook
# docs/tutorial.py` (or in JupyterLab with jupytext installed), and run it from the
# repository's root, where `scenarios/` and `studies/` are. Everything is on the defaults; it
# takes one to two minutes on a 2-core machine (the first time also builds the FMUs, and on a
# new machine compiles the catenary's kernel once).
#
# The test suite runs it from top to bottom (`tests/system/test_tutorial.py`).

# %%
from pathlib import Path

import matplotlib.pyplot as plt

import ocsim

OUT = Path("out") / "tutorial"

# %% [markdown]
# ## 1. The EN 50318:2002 reference case at 300 km/h
#
# `ocsim.run` does what `ocsim run` does: it builds the FMUs the scenario needs (once), couples
# them for the scenario's 4.6 s and returns the run folder as a `Run`. `overwrite=True`
# replaces the run of an earlier execution of this notebook.

# %%
run = ocsim.run("scenarios/en50318_2002_300.toml", out=OUT / "en50318_300", overwrite=True)
run

# %% [markdown]
# The EN 50317 statistics of the contact force over spans 5 and 6, beside the ranges that
# EN 50318:2002 sets at 300 km/h:

# %%
from ocsim.line.en50318 import check_en50318

stats = run.statistics["pantograph1"]
for row in check_en50318(stats, 300):
    print(f"{row['quantity']:22s} {row['value']:9.2f}   range {row['low']:g} – {row['high']:g}"
          f"   {'in' if row['inside'] else 'OUT'}")

# %% [markdown]
# ## 2. The results as an xarray Dataset
#
# `Run.to_xarray()` reads lazily: the time coordinate now, a signal's values when they are
# used. Every variable carries its unit and the FMU's description; vectors such as the
# support uplift have their own dimension.

# %%
ds = run.to_xarray()
ds

# %%
force = ds["pantograph1.contact_force"]
position = ds["pantograph1.x"]
print(force.attrs["units"], "—", force.attrs["description"])

# %% [markdown]
# The contact force over the pantograph's position: as recorded (every 1 ms) and filtered
# 0–20 Hz as EN 50317 evaluates it (the filter of the summary), with the evaluated spans 5
# and 6 (60 m each) shaded and the statistics' mean and mean ± 3σ:

# %%
from ocsim.line.postprocess import filter_contact_force

filtered = filter_contact_force(force.values, 1.0 / ds.attrs["output_interval"])
m, s = stats["mean"], stats["std"]

fig, ax = plt.subplots(figsize=(10, 4))
ax.plot(position, force, lw=0.5, color="0.7", label="recorded")
ax.plot(position, filtered, lw=1.0, color="tab:blue", label="filtered 0–20 Hz")
ax.axvspan(240.0, 360.0, color="tab:green", alpha=0.08, label="spans 5–6")
ax.axhline(m, color="k", lw=1, label=f"mean {m:.1f} N")
ax.axhline(m + 3 * s, color="tab:red", ls="--", lw=1, label=f"mean ± 3σ (σ = {s:.1f} N)")
ax.axhline(m - 3 * s, color="tab:red", ls="--", lw=1)
ax.set_xlabel(f"pantograph position [{position.attrs['units']}]")
ax.set_ylabel(f"contact force [{force.attrs['units']}]")
ax.set_title(ds.attrs["title"])
ax.legend(loc="upper right", fontsize=8)
plt.show()

# %% [markdown]
# ## 3. A quick study
#
# `ocsim.study` runs a study file on Dask, every case (a point of the swept parameter × a wind
# seed) an ordinary run folder. The seed paper's §4.1 sweeps the mean wind speed U; its
# `quick` variant runs U = 10 and 20 m/s, 8 s each, with 2 seeds: seconds, to see the chain
# work (the full study is 20 cases of 80 s).

# %%
study = ocsim.study("studies/wind_speed.toml", out=OUT / "wind_speed-quick", quick=True,
                    workers=2)
study.counts

# %% [markdown]
# The aggregates: per point, the mean over the seeds and the half-width of its 95 %
# confidence interval, for every quantity of the study table (here the seed's eq. 16 index
# b_g [m·s] and the lateral mid-span displacement of span 5 [m]):

# %%
agg = study.aggregates
agg[["U", "n", "b_g.mean", "b_g.ci95", "midspan5.lateral.median.mean"]]

# %% [markdown]
# The study folder also holds the seed's figures and `index.html`, which shows each figure
# beside the seed's claim from the study file and our verdict:

# %%
print(study.page)
sorted(p.name for p in study.plots)
