site_name: railseat
site_description: Load sharing ratio and rail seat loads under moving trains
repo_url: https://github.com/railseat/railseat
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - Concepts: guide/concepts.md
      - Units and errors: guide/units.md
      - Run files, study files, parameter sets: guide/files.md
      - Studies on one machine and on a cluster: guide/studies.md
      - Outputs and their formats: guide/outputs.md
      - The design rail seat load: guide/design-load.md
  - Tutorials:
      - LSR and design load of my track: tutorials/01_my_track.md
      - Rail seat load histories for a tunnel model: tutorials/02_rsl_for_a_tunnel_model.md
      - Build my own prediction model: tutorials/03_my_prediction_model.md
      - A parameter study on a dask cluster: tutorials/04_dask_study.md
  - LSR atlas (track × vehicle): atlas.md
  - Theory: theory.md
  - Validation: validation.md
  - For contributors: contributing.md
  - Reference:
      - Run-file keys: reference/run-file.md
      - Study-file keys: reference/study-file.md
      - Parameter-set keys: reference/parameter-set-keys.md
      - Built-in parameter sets: reference/parameter-sets.md
      - Command line: reference/cli.md
      - Python API: reference/api/index.md
hooks:
  - docs/hooks.py
plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen_reference.py
        - docs/gen_tutorials.py
        - docs/gen_atlas.py
        - docs/gen_design_load.py
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
exclude_docs: |
  *.py
  assets/katex/README.md
extra_css:
  - assets/katex/katex.min.css
extra_javascript:
  - assets/katex/katex.min.js
  - assets/katex/auto-render.min.js
  - assets/javascripts/katex-init.js
