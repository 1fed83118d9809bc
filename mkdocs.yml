# The documentation site: `pip install ".[docs]" && mkdocs build --strict`
# (CI builds it so, then checks its links and looks at it in a browser:
# scripts/check_site.py; `mkdocs serve` to browse). The home page is the
# README, the benchmarks and architecture pages BENCHMARKS.md and
# ARCHITECTURE.md, all pulled in by docs/hooks.py; the API
# reference comes from the numpydoc docstrings (mkdocstrings); the tutorial
# notebook is executed at build time (mkdocs-jupyter).
site_name: twmr
site_description: PFC with disturbance observers for a two-wheeled mobile robot with an arm
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  # The system's fonts: the site reads offline (no request to Google Fonts).
  font: false
  features:
    - navigation.sections
    - content.code.copy
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocs-jupyter:
      execute: true
      # Executed at every build: its output depends on the code, not only on
      # the notebook (the plugin's cache keys on the notebook).
      cache: false
      allow_errors: false
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            # Roles shown as code, real defaults, **options as optional.
            extensions:
              - docs/griffe_twmr.py:TwmrDocs
            docstring_style: numpy
            # The controllers document their **options as parameters (numpydoc
            # allows it); griffe would call each one unknown.
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            members_order: source
            merge_init_into_class: true
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
validation:
  links:
    not_found: warn
    absolute_links: info
    unrecognized_links: info
nav:
  - Home: index.md
  - Tutorial: tutorial.ipynb
  - The defaults: defaults.md
  - The model: model.md
  - Reproducing the paper: reproduction.md
  - PFC designs: design.md
  - Reliability: reliability.md
  - Comparison: comparison.md
  - Turning: turning.md
  - Sweep: sweep.md
  - MuJoCo check: mujoco.md
  - Identification from logs: identification.md
  - The log format: log_format.md
  - Limits and input checks: limits.md
  - Fuzzing: fuzzing.md
  - Sensing: sensing.md
  - Command shaping: shaping.md
  - Stale and lost channels: faults.md
  - Gymnasium environments: envs.md
  - Benchmarks: benchmarks.md
  - On the robot (C ABI): c_abi.md
  - Architecture: architecture.md
  - The package's layers: layers.md
  - Adding a controller: adding_a_controller.md
  - API reference:
      - Simulation: api/simulation.md
      - Scenarios and files: api/scenarios.md
      - Robot and plant: api/robot.md
      - Batches and analysis: api/analysis.md
      - Plots and animation: api/plotting.md
      - Logs, replay, identification: api/logs.md
      - Environments: api/envs.md
      - Errors: api/exceptions.md
exclude_docs: |
  hooks.py
  griffe_twmr.py
  figures/metrics.csv
