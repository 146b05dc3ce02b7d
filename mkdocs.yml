# The documentation site: `bash scripts/docs` builds it into site/ (warnings are errors).
site_name: mocapfill
site_description: Reconstruct missing markers in optical motion capture
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false  # the site opens from the file system too (site/index.html)

exclude_docs: |
  hooks/

hooks:
  - docs/hooks/repo_files.py  # README.md on the home page, the model cards as models/*.md

validation:
  links:
    absolute_links: warn
    # a link to neither a page nor a file: an error like any other
    unrecognized_links: warn
    anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]  # read statically by griffe: mocapfill itself need not be installed
          options:
            docstring_style: numpy
            allow_inspection: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_submodules: false
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            heading_level: 2

nav:
  - Home: index.md
  - User guide:
      - Set up: guide/setup.md
      - Commands: guide/commands.md
      - The default fill: guide/fill.md
      - Fill methods: guide/methods.md
      - The report: guide/report.md
      - The report in full: report.md
      - Online filling: guide/online.md
      - Batches and clusters: batch.md
      - Training the networks: guide/training.md
      - Fitting a lab's blend: guide/fit-blend.md
      - What fill promises: guide/guarantees.md
      - File formats: guide/formats.md
      - Python: guide/python.md
      - In a notebook: guide/notebook.md
      - Layout, tests and data: guide/contributing.md
  - Results and experiments:
      - In brief: results-summary.md
      - The paper's experiments: results.md
      - Cross-validated default fill: default-fill-cv.md
      - Every fill, take by take: default-fill.md
      - Classical fills: classical-fills.md
      - Uncertainty (σ): uncertainty.md
      - Speed and memory: bench.md
      - Rendered training data: synth.md
      - Rendered training data, table: synth-table.md
      - Evaluation reports:
          - Table 2: results/table2.md
          - Long gaps: results/long-gaps.md
          - Gap duration: results/gap-duration.md
          - Generalization: results/generalization.md
      - Experiments:
          - experiments/index.md
          - bidir_net: experiments/bidir_net.md
          - causal_prior: experiments/causal_prior.md
          - constraints: experiments/constraints.md
          - gap_net_arch: experiments/gap_net_arch.md
          - gap_net_lr: experiments/gap_net_lr.md
          - long_takes: experiments/long_takes.md
          - online_blend: experiments/online_blend.md
          - pca_align: experiments/pca_align.md
          - pca_context: experiments/pca_context.md
          - rigid_place: experiments/rigid_place.md
          - rigid_weights: experiments/rigid_weights.md
          - similar_corpus: experiments/similar_corpus.md
          - similar_settings: experiments/similar_settings.md
          - tits_orders: experiments/tits_orders.md
  - Design:
      - Design notes: design.md
      - The networks: networks.md
      - Model cards:
          - lstm-cmu41: models/lstm-cmu41.md
          - bidir-cmu41: models/bidir-cmu41.md
          - blend: models/blend.md
          - online-blend: models/online-blend.md
  - API reference:
      - api/index.md
      - Core types: api/core.md
      - mocapfill.io: api/io.md
      - mocapfill.fills: api/fill.md
      - mocapfill.nn: api/nn.md
      - mocapfill.ensemble: api/ensemble.md
      - mocapfill.methods: api/methods.md
      - mocapfill.synth: api/synth.md
      - mocapfill.report: api/report.md
      - mocapfill.tasks: api/tasks.md
      - mocapfill.evaluation: api/evaluation.md
