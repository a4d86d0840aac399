# The documentation site: `mkdocs build --strict` (CI builds it so; a broken link, a missing
# page or an unresolved API reference fails the build). `mkdocs serve` previews it locally.
site_name: taichi-lube
site_description: Piston-skirt mixed lubrication, after Benbrik et al. (2025) and Zhu et al. (1992)
repo_url: null
docs_dir: docs
theme:
  name: readthedocs
nav:
  - Home: index.md
  - The model: model.md
  - Validation: validation.md
  - The case's inputs: inputs.md
  - Performance: performance.md
  - Command line: cli.md
  - Studies: studies.md
  - Architecture: architecture.md
  - Extending the model: extending.md
  - The engine cycle: cycle.md
  - The elastic skirt: elastic.md
  - Derivations: derivations.md
  - Numerical settings: tuning.md
  - Python API: api.md
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            show_source: false
            show_root_heading: true
            members_order: source
            docstring_style: sphinx
            show_if_no_docstring: false
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
