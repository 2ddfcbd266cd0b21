mission:
  name: bad
route:
  waypoints:
    - {lat_deg: 33.0, lon_deg: -117.0}
tree:
  type: sequence
  memory: no
  children:
    - type: stop
