site_name: quadlaw
site_description: Nonlinear quadcopter simulation and control
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/_ext/sphinx_roles.py:SphinxRoles
            docstring_style: numpy  # the extension writes the argument lines as numpy sections
            docstring_options:
              warn_missing_types: false  # a row's type is the signature's annotation, when it has one
            docstring_section_style: table
            show_source: false
            show_root_heading: false
            heading_level: 3
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
nav:
  - Getting started: index.md
  - Architecture: architecture.md
  - Model and conventions: conventions.md
  - Errata: errata.md
  - Controllers:
      - Choosing a controller: choosing.md
      - Overview: controllers.md
      - fl-pd: controllers/fl-pd.md
      - fl-backstepping: controllers/fl-backstepping.md
      - fl-smc and fl-smc-eq: controllers/fl-smc.md
      - pid and pid-lqr: controllers/pid.md
      - se3: controllers/se3.md
  - Simulator: simulator.md
  - Events and faults: events.md
  - Disturbances and references: disturbances.md
  - Extending: extending.md
  - Reproduction report: report.md
  - Studies: studies.md
  - Model-based design: model_based.md
  - Gymnasium: gym.md
  - Testing: testing.md
  - API reference: api.md
