# The documentation: `mkdocs build --strict` (in .ci/run and tests/test_docs.py) builds docs/
# into site/ (git-ignored); `mkdocs serve` shows it while writing.
site_name: radiosity
site_description: A radiosity-focused architectural lighting simulator
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Using it:
      - Commands: commands.md
      - The scene file: scene-file.md
      - Outputs: outputs.md
      - Python API: api.md
  - Topics:
      - Daylight: daylight.md
      - Glare: glare.md
      - Standards: standards.md
      - Models from other tools: models.md
      - The lighting report: report.md
      - Rendering: rendering.md
      - Walkthrough and export: walkthrough.md
      - Large scenes: large-scenes.md
  - Inside:
      - How it works: how-it-works.md
      - Validation: validation.md
      - Benchmarks: benchmarks.md
  - Engineering notes:
      - "The cold analyze (cli-2s)": notes/cli-2s.md
      - "Zones' own hierarchy (zone-hier)": notes/zone-hier.md
      - "Per-surface accuracy (hier-accuracy)": notes/hier-accuracy.md
      - "Mirror and pane links (hier-specular)": notes/hier-specular.md
      - "Dim rooms of a building (hier-dimrooms)": notes/hier-dimrooms.md
      - "Visibility through a door (hier-visibility)": notes/hier-visibility.md
