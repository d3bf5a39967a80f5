format: jb-book
root: intro
chapters:
  - file: method
  - file: validation
  - file: results
  - file: scaling
  - file: identify
  - file: limits
  - file: reproduce
