site_name: torchrl-abs
site_description: Adversarial body-shape search for legged robots, on TorchRL and MuJoCo
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Concepts:
      - The body-shape model: concepts.md
      - The batched env and the transform: env.md
  - Guides:
      - Training and evaluating policies: training.md
      - Robust training: robust.md
      - The attack: attack.md
      - Bring your own policy: policies.md
      - Bring your own robot: robots.md
      - Bring your deployed policy: contracts.md
      - The robustness leaderboard: leaderboard.md
      - Real robots, the Unitree humanoids: unitree.md
      - "Beyond shape: mass, friction, joints, latency": physics.md
      - Pictures, animations and the ε sweep: pictures.md
      - Running on a cluster (Ray): cluster.md
  - Benchmarks: benchmarks.md
  - Results: results.md
  - API reference: api.md
  - Development: development.md
  - Changelog: changelog.md
markdown_extensions:
  - tables
  - admonition
  - pymdownx.superfences
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: google
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
validation:
  links:
    not_found: warn
    anchors: info
    absolute_links: info
    unrecognized_links: info
