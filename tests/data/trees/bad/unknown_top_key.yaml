mission:
  name: bad
rout:
  waypoints:
    - {lat_deg: 33.0, lon_deg: -117.0}
tree:
  type: stop
