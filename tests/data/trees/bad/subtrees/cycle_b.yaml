tree:
  type: subtree
  file: cycle_a.yaml
