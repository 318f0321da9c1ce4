# The documentation site: the pages of docs/ and an API reference generated from the docstrings
# (mkdocs-material + mkdocstrings, the docs extra). tests/test_api_docs.py builds it with --strict,
# so a broken reference fails `make test`. Build it yourself: .venv/bin/mkdocs build --strict
site_name: RECNA Lab
docs_dir: docs
site_dir: out/site
theme:
  name: material
  features: [navigation.sections]
exclude_docs: |
  seeds/seed_*/
  reproduce/lab/
  reproduce/paper/
  studies/
  behaviours-study/
validation:
  omitted_files: info     # a page not in nav is still built and link-checked
  absolute_links: warn
  unrecognized_links: warn
  anchors: info
  not_found: info          # pages link to files beside docs/ (worlds/SCHEMA.md), outside the site
nav:
  - Home: index.md
  - The command line: cli.md
  - Results: results.md
  - Open to the field: field.md
  - The lab: lab.md
  - What the lab trusts: security.md
  - Architecture: architecture.md
  - Worlds: worlds.md
  - Editing worlds: world-editing.md
  - INASY, the teacher: teacher.md
  - The reservoir: reservoir.md
  - Online learning: online.md
  - Behaviours: behaviours.md
  - Localization: localization.md
  - Why E3 fails (attribution): attribution.md
  - Committed runs:
      - Ablation: ablation/ablation.md
      - "Factorial: teacher, exploration, learner in E3": factorial/factorial.md
      - About the factorial: factorial/README.md
      - Reproduction (root seed 2009): reproduce/report.md
      - Twelve root seeds: seeds/seeds.md
      - About the seeds runs: seeds/README.md
      - Localization study: localization/localization.md
  - API reference:
      - api/index.md
      - The robot (sim): api/sim.md
      - Worlds: api/worlds.md
      - The teacher: api/teacher.md
      - The reservoir: api/reservoir.md
      - Runs, controllers, recordings: api/app.md
      - Gymnasium, Minari, reservoirpy: api/field.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
