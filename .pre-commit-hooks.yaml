# fxc as a pre-commit hook: lints the COLLADA documents a commit touches.
# In a project's .pre-commit-config.yaml:
#   - repo: <this repository's URL>
#     rev: <a tag or commit>
#     hooks:
#       - id: fxc-lint
- id: fxc-lint
  name: fxc lint (COLLADA FX effects)
  description: load, resolve and compile every material; report every diagnostic
  entry: fxc lint
  language: python
  files: \.(dae|zae)$
  require_serial: true
