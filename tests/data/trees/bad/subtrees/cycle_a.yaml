tree:
  type: subtree
  file: cycle_b.yaml
