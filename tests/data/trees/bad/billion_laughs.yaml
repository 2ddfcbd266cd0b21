mission:
  name: bad
route:
  waypoints:
    - {lat_deg: 33.0, lon_deg: -117.0}
a: &a [x, x, x, x, x, x, x, x, x]
b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]
c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]
tree:
  type: stop
