# The documentation site: `mkdocs build --strict` (CI) or `mkdocs serve`; needs glshade[docs].
# Why MkDocs, and how the pages are made: docs/design.md, "How these pages are built".
site_name: glshade
site_description: Phong lighting rendered headlessly in GLSL, checked against a NumPy reference
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false  # pages open from the file system too (site/index.html)
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - toc.follow
    - content.code.copy
  palette:
    scheme: default

markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - attr_list
  - pymdownx.superfences
  - pymdownx.highlight:
      use_pygments: true
  - pymdownx.inlinehilite

hooks:
  - scripts/mkdocs_hooks.py  # "SPEC section N" links to the spec's section N on every page

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            docstring_section_style: table
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - "User's guide":
      - Python and the command line: usage.md
      - Scenes and cameras: scenes.md
      - Light types: lights.md
      - Textures and file materials: textures.md
      - Batch rendering: batch.md
      - Untrusted input: untrusted.md
      - The CPU reference and parity: parity.md
      - Shadows: shadows.md
      - Teaching: teaching.md
      - Learning GLSL lighting: guide.md
      - The playground: playground.html
  - Measurements:
      - Measured: measured.md
      - The error budget: error-budget.md
      - Speed against error: speed.md
      - The speed-against-error table: bench/speed_vs_error.md
      - Less work than the bare draw: less-work.md
  - The contract: spec.md
  - Design:
      - A map of the package: design.md
      - How it works: how-it-works.md
      - Testing: testing.md
      - Dependencies: dependencies.md
  - API reference:
      - The glshade namespace: api/index.md
      - Scenes: api/scene.md
      - Cameras: api/camera.md
      - Lighting: api/lighting.md
      - Normals: api/normals.md
      - Preparation: api/prepare.md
      - Composing scenes: api/compose.md
      - Back ends: api/backends.md
      - The GL renderer: api/gl.md
      - The CPU reference: api/reference.md
      - Shadows: api/shadows.md
      - Exact visibility: api/raycast.md
      - Images: api/image.md
      - Comparison and testing: api/compare.md
      - Loading files: api/loading.md
      - Untrusted input: api/limits.md
      - "Users' shaders": api/shaders.md
      - Batch rendering: api/batch.md
      - Tools: api/tools.md
