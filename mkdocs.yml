site_name: simgrasp
site_description: Physics-validated dual-arm grasp pairs from single-arm parallel-jaw grasps
docs_dir: docs
site_dir: site

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - Using simgrasp:
      - The pipeline: pipeline.md
      - GraspNet-1B input: graspnet.md
      - Generating datasets: generate.md
      - Recordings and replay: recordings.md
      - The report: report.md
  - Models:
      - Force closure: force-closure.md
      - The gripper: gripper.md
      - Simulation: simulation.md
  - Reference:
      - Dataset format: dataset.md
      - Configuration: configuration.md
      - API: api.md
  - Figures:
      - Validation: validation.md
      - Benchmarks: benchmarks.md

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            docstring_style: google
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences

extra_javascript:
  - javascripts/mathjax.js
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js
