mission:
  name: bad
tree:
  type: stop
