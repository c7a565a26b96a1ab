# The documentation site: .venv/bin/mkdocs build --strict (or make docs) writes site/.
# Pages are docs/*.md; numbers in them are generated blocks (python docs/blocks.py); the API
# reference comes from the docstrings (mkdocstrings); docs/hooks.py adds the committed result
# figures (results/paper/*.png) to the site.
site_name: hybridnav
site_description: >-
  Hybrid mobile-robot navigation: checkpoint planning, EKM target reaching, Braitenberg
  avoidance and command fusion (Low, Leow & Ang, 2002), reproduced.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  *.py
  __pycache__/

theme:
  name: material
  font: false          # no web fonts: the site builds and reads offline
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: light mode}

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - md_in_html
  - def_list
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences
  - toc:
      permalink: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The command line: cli.md
  - Concepts and configuration: concepts.md
  - The paper:
      - EKM target reaching (§3.1): ekm.md
      - Navigation (§3.2): navigation.md
      - Results: results.md
  - Beyond the paper:
      - The pybullet backend: pybullet.md
      - Sweeps and clusters: sweeps.md
      - The gymnasium environment: gymnasium.md
      - The leaderboard: compare.md
      - Writing a plugin: plugins.md
  - Files:
      - File formats: file-formats.md
      - World files: worlds.md
  - Development:
      - Benchmarks: benchmarks.md
      - Development: development.md
  - API reference:
      - reference/index.md
      - Interfaces and values: reference/interfaces.md
      - Plugins and registries: reference/plugins.md
      - The runtime: reference/runtime.md
      - The §3.1 engine: reference/trials.md
      - Result files: reference/io.md
      - Contracts: reference/contracts.md
      - Gymnasium: reference/envs.md
      - The leaderboard: reference/leaderboard.md
