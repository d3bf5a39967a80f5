title: capscale — capsules in planar extension
author: the capscale developers
copyright: "2026"
only_build_toc_files: true

execute:
  execute_notebooks: force     # every build re-reads the dataset (no solving in the book)
  timeout: 600
  allow_errors: false

parse:
  myst_enable_extensions:
    - dollarmath
    - amsmath
    - colon_fence

html:
  use_repository_button: false
  use_issues_button: false

sphinx:
  config:
    # MathJax 3 served from the book itself (npm mathjax@3, see `make book`):
    # the build and the pages work offline
    mathjax_path: mathjax/tex-chtml.js
    html_static_path: ["_vendor"]   # not _static: Jupyter Book would load every .js there
    suppress_warnings: ["mystnb.unknown_mime_type"]
