# The manual: `pip install '.[docs]'`, then `mkdocs serve` (live) or `mkdocs build --strict` (into site/).
site_name: gekko_tow
site_description: Optimal trajectory generation for aerially towed cable systems, with GEKKO
repo_name: gekko_tow
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true
            filters: ["!^_"]

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - tutorials/index.md
      - Your own vehicle: tutorials/vehicle.md
      - Your own path: tutorials/path.md
      - Solve, save, reload and replay in Python: tutorials/python.md
      - Fly in turbulence: tutorials/turbulence.md
      - Sweep on a cluster: tutorials/sweep.md
  - How-to guides:
      - how-to/index.md
      - Hand a path to an autopilot: how-to/autopilot.md
  - Reference:
      - Command line: reference/cli.md
      - Scenario files: reference/scenario-files.md
      - Result tables: reference/results.md
      - Package layout: reference/layout.md
  - Modelling and formulation: modelling.md
  - "Back ends: GEKKO and CasADi": backends.md
  - Paper reproduction:
      - reproduction/index.md
      - "Section III: model validation": reproduction/sec3.md
      - "Section V.A: constant ground speed": reproduction/sec5a.md
      - "Section V.B: constant airspeed": reproduction/sec5b.md
      - "The paper's readings": reproduction/paper-readings.md
      - "Section V.C: transition": reproduction/sec5c.md
      - "Beyond the paper: wind envelope": reproduction/envelope.md
      - "Beyond the paper: closed loop": reproduction/closed-loop.md
      - "Beyond the paper: estimation": reproduction/estimation.md
  - Reliability promises: reliability.md
  - Performance: performance.md
  - API reference:
      - api/index.md
      - gekko_tow: api/top.md
      - Model: api/model.md
      - Simulation: api/simulation.md
      - Optimisation: api/optimisation.md
      - Reporting: api/reporting.md
      - Interface: api/interface.md
  - Development and this manual: development.md
  - Changelog: changelog.md
