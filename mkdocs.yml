# The documentation site: `mkdocs build --strict` (tests/system/test_docs_site.py runs it),
# `mkdocs serve` to read it while writing. Pages: docs/; generated pages and the repository's
# READMEs are added at each build by docs/hooks.py (nothing generated is a file of the tree).
site_name: ocsim
site_description: Railway overhead contact line under 3D stochastic wind with a moving pantograph, as FMI 2.0 co-simulation FMUs
docs_dir: docs
site_dir: build/site
use_directory_urls: false
exclude_docs: |
  *.py
  __pycache__/
hooks:
  - docs/hooks.py
extra_css:
  - stylesheets/extra.css
theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
    - search.highlight
  palette:
    primary: indigo
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [build/docs-src]   # this checkout's packages by their installed names (docs/hooks.py)
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            show_signature_annotations: true
            separate_signature: true
validation:
  nav:
    omitted_files: info
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.highlight
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorial (notebook): tutorial.md
  - Concepts:
      - concepts/index.md
      - Architecture: concepts/architecture.md
  - How-tos:
      - A custom catenary: howto/custom-catenary.md
      - A wind sweep on a cluster: howto/wind-sweep-cluster.md
      - The FMUs in libcosim and ecos: howto/other-masters.md
      - One SSP archive: howto/ssp.md
      - SSP and the masters in detail: howto/ssp-masters.md
  - Models:
      - Wind field: models/wind.md
      - Catenary: models/catenary.md
      - Pantograph: models/pantograph.md
  - Reference:
      - Scenario keys: reference/scenario-keys.md
      - Study keys: reference/study-keys.md
      - FMU variables: reference/fmu-variables.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
      - The master in detail: reference/master.md
  - Validation:
      - validation/index.md
      - The seed's studies: validation/studies.md
  - Design documents:
      - documents.md
      - SPEC (the design): SPEC.md
      - FMI notes: FMI-NOTES.md
      - Reference data: REFERENCE-DATA.md
      - Performance: performance.md
  - Journal: journal/README.md
