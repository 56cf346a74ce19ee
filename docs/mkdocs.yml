# The nmb-lightning manual. Build (from the repository root):
#   mkdocs build --strict -f docs/mkdocs.yml -d /tmp/site
# Pages link to repository files outside docs/manual as code spans, never as links, so every
# link here is checked and resolves.
site_name: nmb-lightning
site_description: Neural Motion Blending across arbitrary character topologies, on PyTorch Lightning
docs_dir: manual
strict: true
theme:
  name: mkdocs
markdown_extensions:
  - toc:
      permalink: false
  - tables
  - fenced_code
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started:
      - Install: install.md
      - Testing: testing.md
      - Command-line tools: commands.md
  - Using it:
      - Preprocessing: preprocessing.md
      - Training: training.md
      - Blending: blending.md
      - Evaluation: evaluation.md
      - Blender add-on: blender-addon.md
      - Sweeps and reports: sweeps-and-reports.md
      - On a GPU cluster: gpu-cluster.md
  - Results and internals:
      - Figures: figures.md
      - The procedural zoo: zoo.md
      - The motion core: motion-core.md
      - Conformance: conformance.md
      - Architecture: architecture.md
      - Method notes: spec.md
      - Data licences: data-licences.md
