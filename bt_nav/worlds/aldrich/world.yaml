# Aldrich Park, University of California, Irvine: a sunken bowl ringed by tall buildings and trees,
# where GPS is biased and noisy, worst near the first waypoints of the road-following loop
# (docs/design.md#the-parks). Geometry is in world.geojson; sources in ../SOURCES.md.
name: aldrich
title: Aldrich Park, UC Irvine

# Local east-north-up frame: tangent point at the centre of the park's perimeter path (a circle of
# radius ~142 m fitted to the aldrich_ssl_to_physics waypoints).
frame:
  lat0_deg: 33.64595
  lon0_deg: -117.84272

# Date used for magnetic declination (WMM2025 covers 2025-2030 only; the trials were in 2019).
date: 2025-06-01

raster_resolution_m: 0.1     # top-down raster cell (see encinitas/world.yaml)
gps_resolution_m: 1.0        # GPS-quality field cell
margin_m: 15.0               # background terrain beyond the outermost feature

default_terrain: grass       # lawns between the paths

# Terrain classes: same surfaces and sources as encinitas/world.yaml (speed_factor's loss is scaled by
# the robot's calibrated surface_loss_scale, bt_nav/worlds/robot.yaml).
terrain_classes:
  sidewalk:
    rolling_resistance: 0.015  # rubber tyres on concrete: 0.010-0.020 (Gillespie 1992)
    max_speed_mps: 1.5         # assumed
    turn_efficiency: 0.9       # assumed
    slip: 0.02                 # assumed
    speed_factor: 1.0          # paved ground: the pulse's full speed (the calibrated speed_scale is measured here)
  grass:
    rolling_resistance: 0.08   # mown turf: ~0.05-0.10 (Wong, Theory of Ground Vehicles); assumed within it
    max_speed_mps: 1.0         # assumed
    turn_efficiency: 0.55      # assumed
    slip: 0.08                 # assumed (Wong: ~5-15 % on firm soil)
    speed_factor: 0.75         # assumed: turf drag and bumps on 120 mm wheels; 5x the paved rolling resistance
  rough:
    rolling_resistance: 0.15   # mulch under the tree groves; loose soil ~0.1-0.3 (Wong); assumed
    max_speed_mps: 0.7         # assumed
    turn_efficiency: 0.45      # assumed
    slip: 0.15                 # assumed
    speed_factor: 0.55         # assumed: loose mulch, 10x the paved rolling resistance
  slope:
    rolling_resistance: 0.10   # assumed: grass banks of the bowl (slope work comes from the elevation model)
    max_speed_mps: 0.8         # assumed
    turn_efficiency: 0.5       # assumed
    slip: 0.12                 # assumed
    speed_factor: 0.7          # assumed: grass bank (the grade's own slow-down comes on top)

# A sunken bowl: elevation = base_m - depth_m * (1 + cos(pi * r / radius_m)) / 2 for r < radius_m,
# so the floor is level, the banks are steepest half-way and the slope fades out at the rim.
elevation:
  model: bowl
  base_m: 20.0                 # assumed: rim height above sea level, approximate from public maps
  centre_lat_deg: 33.64595     # assumed: the centre of the perimeter path
  centre_lon_deg: -117.84272
  radius_m: 160.0              # assumed: a little beyond the perimeter path (r ~142 m)
  depth_m: 6.0                 # assumed: "sunken bowl" (paper); 5-8 m below the ring by eye from the paper's photo

# GPS away from the GPS zones (the park's rim and beyond): open-sky smartphone figures.
# sigma_m is the per-axis standard deviation of the Gauss-Markov error (horizontal RMS = sqrt(2) * sigma_m).
# The whole bowl and the worst spots are gps_zone features in world.geojson (sigma 10-18 m, tau
# 60-150 s: Zandbergen & Barbeau 2011 report smartphone errors growing several-fold, to tens of
# metres, among buildings and under cover).
gps:
  sigma_m: 2.0                 # van Diggelen & Enge 2015: ~4.9 m 95 % horizontal, open sky
  tau_s: 30.0                  # assumed
  white_sigma_m: 0.5           # assumed
  dropout_rate_hz: 0.0         # assumed
  hold_prob: 0.02              # assumed

compass_interference:
  - name: utility vault by the west loop
    lat_deg: 33.6463106
    lon_deg: -117.8433668
    radius_m: 6.0
    deviation_deg: -10.0       # assumed: buried steel deflects a phone magnetometer by ~10 deg nearby

default_route: aldrich_road_following

# Start poses: 4 m before WP1 along the sidewalk, facing WP1 (heading clockwise from true north).
starts:
  aldrich_road_following:
    lat_deg: 33.6455992
    lon_deg: -117.8428194
    heading_deg: 147.0
  aldrich_ssl_to_physics:
    lat_deg: 33.6460229
    lon_deg: -117.8412145
    heading_deg: 174.0
  aldrich_grass_loop:
    lat_deg: 33.6448343
    lon_deg: -117.8431655
    heading_deg: 236.4
  aldrich_road_following_paper_spacing:   # the lab route's start: the same first waypoint
    lat_deg: 33.6455992
    lon_deg: -117.8428194
    heading_deg: 147.0
