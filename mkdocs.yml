# Documentation site of maglev_sym: `mkdocs build --strict` (make docs) -> build/site.
# The pages are assembled at build time by docs/site/hooks.py from README.md,
# docs/*.md, figures/*.png and generated/*.h (never copied into the repository),
# plus the site's own pages in docs/site/pages and an API reference from the
# numpydoc docstrings (mkdocstrings).  The navigation is built by the hook, so a
# missing optional page only drops out of the menu.
# The site is self-contained (tests/test_docs_site.py): the mathematics is typeset at
# build time (TeX -> MathML, docs/site/site_math.py), no web fonts, no script,
# stylesheet or image from the network.
site_name: maglev_sym
site_description: >-
  The nested-saturation maglev controller: derived in SymPy, generated into C99,
  verified and simulated.
docs_dir: docs/site/pages
site_dir: build/site
use_directory_urls: true
strict: true

theme:
  name: material
  font: false            # no Google Fonts request: the site works offline
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.highlight

hooks:
  - docs/site/hooks.py

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    absolute_links: info
    unrecognized_links: warn

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - attr_list
  - md_in_html
  - admonition
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight:
      anchor_linenums: false
  - pymdownx.arithmatex:     # keeps the TeX away from Markdown; the hook makes it MathML
      generic: true

extra_css:
  - stylesheets/math.css

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              # modules with known docstring problems, parsed without warnings until fixed
              - docs/site/griffe_extensions.py:TolerantDocstrings:
                  modules:
                    maglev_sym.sweeps.run: >-
                      run_sweep: the paragraph after 'grace' in Parameters is parsed as
                      parameters (move it to a Notes section)
              - docs/site/griffe_extensions.py:RuntimeClassDocstrings
              - docs/site/griffe_extensions.py:SphinxRoles
            docstring_style: numpy
            docstring_section_style: table
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: false
            members_order: [__all__, source]
            filters: ["!^_"]
            show_submodules: false
            merge_init_into_class: true
            heading_level: 1
