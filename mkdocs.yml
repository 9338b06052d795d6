site_name: egjax
site_description: Differentiable JAX solver for growth and electroelastic instabilities of soft spherical shells
repo_name: egjax
strict: true
docs_dir: docs
site_dir: site

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocs-jupyter:
      include: ["*.ipynb"]
      execute: false
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: null
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            heading_level: 3
            members_order: source

validation:
  nav:
    omitted_files: warn  # (hooks.py and the notebooks' .py pairs are static files, not pages)
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model: model.md
  - Conventions: conventions.md
  - Reproduction report: reproduction.md
  - Critical search and statuses: statuses.md
  - Methods and accuracy: methods.md
  - Sensitivities: sensitivities.md
  - Load paths: load-paths.md
  - Sweeps and scaling: sweeps.md
  - Your own energy: energies.md
  - Notebooks:
      - Quickstart: notebooks/quickstart.ipynb
      - Phase diagram: notebooks/phase_diagram.ipynb
      - Sensitivity and inverse design: notebooks/sensitivity_inverse_design.ipynb
      - Your own energy: notebooks/your_own_energy.ipynb
      - Load paths: notebooks/load_paths.ipynb
  - Figure gallery: gallery.md
  - Command line: cli.md
  - API reference: api.md
