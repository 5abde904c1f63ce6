site_name: perfbox
site_description: Trim-based aero-propulsive aircraft performance with adaptive-winglet twist optimisation
docs_dir: docs
site_dir: site
strict: true
hooks:
  - mkdocs_hooks.py
theme:
  name: readthedocs
  navigation_depth: 3
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Worked examples: examples.md
  - Guide:
      - Physics: physics.md
      - File formats: formats.md
      - The CRJ700 example aircraft: crj700.md
      - Configurations (flaps, gear, speedbrakes): configurations.md
      - Module contracts: architecture.md
      - Nomenclature: nomenclature.md
      - Performance charts and emissions: charts.md
      - Validation: validation.md
  - API reference:
      - Overview: api/index.md
      - Compiled kernels: api/compiled.md
      - Atmosphere: api/atmosphere.md
      - Tables: api/tables.md
      - Aircraft: api/aircraft.md
      - Trim: api/trim.md
      - Flight: api/flight.md
      - APDB: api/apdb.md
      - Charts: api/charts.md
      - Plots: api/plots.md
      - Studies: api/studies.md
      - Synthetic aircraft: api/synth.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
not_in_nav: |
  _citation_map.txt
