"""The pages the documentation site adds at build time to what docs/ holds (read by
``docs/hooks.py``, which makes them, and by ``tests/unit/test_documents.py``, which accepts a
link of docs/ to a generated page: the page exists on the site, never as a file). Standard
library only.
"""

#: repository file → its page on the site (the file is read where it lives at each build); a
#: page of docs/ links to the repository file, and the build turns the link into the page's
COPIES = {
    "README.md": "index.md",
    "ARCHITECTURE.md": "concepts/architecture.md",
    "fmus/wind/README.md": "models/wind.md",
    "fmus/catenary/README.md": "models/catenary.md",
    "fmus/pantograph/README.md": "models/pantograph.md",
    "orchestrator/README.md": "reference/master.md",
    "orchestrator/cosim/SSP.md": "howto/ssp-masters.md",
    "studies/README.md": "validation/studies.md",
    "docs/README.md": "documents.md",       # the index of the documents (the home is README)
}

#: generated page of the site → the function of docs/reference_gen.py that writes it
GENERATED = {
    "reference/scenario-keys.md": "scenario_reference",
    "reference/study-keys.md": "study_reference",
    "reference/fmu-variables.md": "fmu_variables",
    "reference/cli.md": "cli_reference",
    "tutorial.md": "tutorial_page",
}
