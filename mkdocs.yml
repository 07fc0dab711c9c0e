site_name: mpic
site_description: Model predictive impedance control with ADRC for safe physical human-robot interaction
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
  - Getting started: getting-started.md
  - The paper's experiments: experiments.md
  - Push it yourself: play.md
  - A Franka FR3: franka.md
  - Python: python-api.md
  - C++: cpp-api.md
  - Other arms: arms.md
  - Safety: safety.md
  - Campaigns: campaigns.md
  - Limits that move: limits.md
  - The bound on the arm: tracking-margin.md
  - The force in the prediction: contact-model.md
  - Passivity: passivity.md
  - What the MPIC does: theory.md
  - The solvers' contract: solvers.md
  - Design: design.md
  - Benchmarks: benchmarks.md
  - Reference:
      - Parameters: reference/parameters.md
      - Log columns: reference/log.md
      - Statuses: reference/statuses.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
