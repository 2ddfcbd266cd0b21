mission:
  name: bad
route:
  waypoints: []
tree:
  type: stop
