site_name: ngsim-pipeline
site_description: NGSIM US-101 / I-80 to trajectory-prediction datasets, and the GNN-RNN that uses them.
docs_dir: docs
# build/ is ignored by git already
site_dir: build/site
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
  - pymdownx.highlight
exclude_docs: |
  generate.py
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Getting the data: data.md
  - The selection:
      - Paper tasks (STP, MTP): selection.md
      - MTP choices: mtp.md
      - CS-LSTM protocol: cslstm.md
      - CS-LSTM models: cslstm-model.md
  - Output: output.md
  - Inspecting with SQL: sql.md
  - Models and training:
      - Models: models.md
      - CS-LSTM experiment: cslstm-experiment.md
  - Data quality: quality.md
  - CLI reference: cli.md
  - Benchmarks: benchmarks.md
  - Guarantees: guarantees.md
  - Adding a task: adding-a-task.md
  - Changelog: changelog.md
# Broken links and anchors fail `mkdocs build --strict`.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
