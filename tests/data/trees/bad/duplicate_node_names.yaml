mission:
  name: bad
route:
  waypoints:
    - {lat_deg: 33.0, lon_deg: -117.0}
tree:
  type: sequence
  name: Drive
  memory: true
  children:
    - type: go_to_waypoint
      name: Drive
    - type: stop
