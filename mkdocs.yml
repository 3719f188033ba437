site_name: shimmy_env
site_description: >-
  Nose-wheel landing-gear shimmy with torsional free play: physics, the NLGShimmy-v0
  Gymnasium environment, damping controllers, batched evaluation and SB3 training.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Quickstart: quickstart.md
  - The environment: env.md
  - The model and its parameters: model.md
  - Limit cycles: lco.md
  - Physics and validation: physics.md
  - Controllers and evaluation: controllers.md
  - Training: training.md
  - Using a shipped policy from SB3: sb3.md
  - Results:
      - NLGShimmy-v0: results/v0.md
      - NLGShimmyRealistic-v0: results/realistic.md
  - Studies:
      - Index: studies/index.md
      - The realistic track: studies/realistic.md
  - More than one machine: scale.md
  - API reference:
      - Physics: api/physics.md
      - Environments: api/envs.md
      - Control: api/control.md
      - Evaluation: api/evaluation.md
      - Training: api/train.md
      - Validation, resources, provenance: api/misc.md
  - Changelog: changelog.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true
exclude_docs: |
  quickstart.py
  pypi.md
  results/*/*.csv
  results/*/*.json
  results/v0/report.md
