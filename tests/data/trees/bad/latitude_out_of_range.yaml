mission:
  name: bad
route:
  waypoints:
    - {lat_deg: 33.0, lon_deg: -117.0}
    - {lat_deg: 133.0, lon_deg: -117.0}
tree:
  type: stop
