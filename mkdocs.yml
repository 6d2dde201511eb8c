site_name: gpcdrive
site_description: Generalized Predictive speed control for drives with resonant two-mass loads
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: readthedocs
nav:
  - Home: index.md
  - Architecture (layers, objects): architecture.md
  - Core (plant, GPC, RST, runtime): design.md
  - Simulation: simulation.md
  - Analysis: analysis.md
  - Verdicts and reports: verdicts.md
  - Induction-machine drive: foc.md
  - C code: codegen.md
  - Tuning: tuning.md
  - Identification: identification.md
  - Scale-out (Dask, Monte-Carlo): scale-out.md
  - Browser app: app.md
  - Command line (errors, outputs, limits, start-up): cli.md
  - Checks (doctests, numpydoc, mypy, docs build): checks.md
  - API reference:
      - Plant: api/plant.md
      - Design: api/design.md
      - Runtime control: api/control.md
      - Simulation: api/simulation.md
      - Analysis: api/analysis.md
      - Code generation: api/codegen.md
      - Tuning: api/tune.md
      - Identification: api/ident.md
      - Executors: api/exec.md
      - Errors: api/errors.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 2
            merge_init_into_class: true
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
