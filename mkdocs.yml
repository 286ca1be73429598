site_name: ddm_mujoco
site_description: Dynamic Diffusion Maps local planning for a mobile robot, simulated in MuJoCo
repo_name: ddm_mujoco
docs_dir: docs
strict: true
exclude_docs: |
  hooks.py
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.suggest
    - content.code.copy
  palette:
    primary: indigo
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            docstring_style: sphinx
            members_order: source
            show_root_heading: true
            heading_level: 2
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The method: method.md
  - Scenarios and maps: scenarios.md
  - Obstacles and motions: obstacles.md
  - Robots and sensors: robots.md
  - Planners: planners.md
  - Benchmarks and results:
      - Benchmarks: benchmarks.md
      - BARN: barn.md
      - Results (generated): results/index.md
  - Plug-ins, stepping API, Gymnasium: extending.md
  - Outputs and videos: outputs.md
  - Watching a run (viewer, MCAP): watching.md
  - Reliability: reliability.md
  - Architecture: architecture.md
  - Reference:
      - Scenario keys: reference/scenario-keys.md
      - Planner parameters: reference/planner-parameters.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
