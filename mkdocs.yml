site_name: railldv
site_description: >-
  Train-borne laser Doppler vibrometer (LDV) measurement of railway track: simulation,
  speckle noise, recordings, after Zeng, Núñez & Li (2024).
repo_name: railldv
docs_dir: docs
site_dir: site
strict: true
hooks:
  - tools/mkdocs_hooks.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn

nav:
  - Home: index.md
  - Guides:
      - Quick start: guides/quickstart.md
      - Plan a campaign: guides/study.md
      - Configuration: guides/configuration.md
      - Process a field recording: guides/field-recording.md
      - Find the sleepers to inspect: guides/find-sleepers-to-inspect.md
      - The lab (V-Track) workflow: guides/lab.md
      - Scaling out on Dask: guides/dask.md
  - Models and methods: models.md
  - Vibration–noise separation: separation.md
  - Processing recordings: processing.md
  - Validating and calibrating: validation.md
  - Sleeper condition: condition.md
  - Reference:
      - Recording format: recording-format.md
      - Results store: results-store.md
      - API:
          - railldv: api/railldv.md
          - railldv.config: api/config.md
          - railldv.dynamics: api/dynamics.md
          - railldv.speckle: api/speckle.md
          - railldv.ldv: api/ldv.md
          - railldv.separation, metrics: api/separation.md
          - railldv.studies: api/studies.md
          - railldv.condition: api/condition.md
          - railldv.recording, railldv.io: api/io.md
          - processing, runs, synthetic: api/processing.md
          - railldv.validation: api/validation.md
          - railldv.viz (figures): api/viz.md
          - railldv.results: api/results.md
          - railldv.parallel: api/parallel.md
          - railldv.rng, units, errors: api/utilities.md
  - Development:
      - Architecture: architecture.md
      - Developing: developing.md
