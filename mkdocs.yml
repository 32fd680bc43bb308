site_name: tiltbench
site_description: Control allocation for over-actuated tilt-rotor aircraft — envs, allocators, training and a benchmark
repo_url: https://github.com/tiltbench/tiltbench
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  make_parameters.py
  make_results.py
  griffe_rst.py
  # benchmark reports as `tiltbench bench` wrote them; their figures are not kept in the repo
  measurements/*_report.md
nav:
  - Getting started: index.md
  - Guides:
      - Vehicle models: models.md
      - Environments and action spaces: environments.md
      - Allocators: allocators.md
      - The benchmark: benchmark.md
      - Training agents: training.md
      - Neural allocator and C export: neural.md
      - Plants, wind and faults: plants.md
      - Cluster backend: cluster.md
      - Examples and plug-ins: extending.md
  - Results: results.md
  - Architecture: architecture.md
  - Physics beyond the seeds: physics.md
  - Agents that fly: agents.md
  - Vehicle parameters: parameters.md
  - API reference:
      - Vehicles: api/vehicles.md
      - Allocators: api/allocators.md
      - Control: api/control.md
      - Environments: api/envs.md
      - Benchmark: api/eval.md
      - Training: api/training.md
      - Executor, artefacts, plugins, CLI: api/infrastructure.md
not_in_nav: |
  measurements/
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/griffe_rst.py:RestToMarkdown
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
