mission:
  name: bad
world: encinitas
route:
  world_route: encinitas_comunity_park
tree:
  type: stop
