format: jb-book
root: intro
chapters:
  - file: method
  - file: validation
  - file: results
  - file: softer
  - file: scaling
  - file: hardness
  - file: dynamics
  - file: identify
  - file: limits
  - file: reproduce
