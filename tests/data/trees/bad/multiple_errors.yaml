mission:
  name: bad
route:
  waypoints:
    - {lat_deg: 33.0, lon_deg: -217.0}
tree:
  type: selector
  memory: false
  children:
    - type: stopp
    - type: timeout
      duration_s: 0
      child: {type: stop}
    - type: go_to_waypoint
      throttle: medium
