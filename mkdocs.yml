site_name: graspexp
site_description: Declarative, config-driven grasp planning experiments in PyBullet, tracked with MLflow
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      toggle:
        icon: material/brightness-4
        name: Light mode

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

# Every link inside the docs must resolve: with strict, each of these is an error.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Grippers and objects: components.md
  - Grasp samplers and coverage: samplers.md
  - Concepts:
      - The grasp trial: concepts/trial.md
      - Outcomes and labels: concepts/labels.md
      - Determinism: concepts/determinism.md
      - Learning and evaluation: concepts/learning.md
  - How-to:
      - Grasps on objects never seen: how-to/novel-objects.md
      - Clearing a table (declutter): how-to/clutter.md
      - Sweeps and the comparison report: how-to/sweeps.md
      - Pictures, replays and the MLflow UI: how-to/pictures.md
      - A shared tracking server: how-to/tracking-server.md
      - Cluster sweeps (SLURM): how-to/slurm.md
      - One collection across machines (Ray): how-to/ray-cluster.md
      - Adding a component: how-to/extend.md
      - Troubleshooting: how-to/troubleshooting.md
  - Reference:
      - Config keys: reference/config.md
      - Package layout: reference/layout.md
      - Stages and files: reference/stages-and-files.md
  - Measured results: results.md
  - Benchmarks: benchmarks.md
  - Reliability: reliability.md
