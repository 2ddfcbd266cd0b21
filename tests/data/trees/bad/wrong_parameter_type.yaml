mission:
  name: bad
route:
  waypoints:
    - {lat_deg: 33.0, lon_deg: -117.0}
tree:
  type: go_to_waypoint
  arrival_radius_m: near
