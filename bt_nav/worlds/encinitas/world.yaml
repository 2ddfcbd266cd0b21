# Encinitas Community Park, Encinitas CA: the paper's flat, open-sky park (docs/design.md#the-parks).
# Geometry (sidewalks, terrain areas, obstacles, GPS zones, the route) is in world.geojson beside
# this file; see ../SOURCES.md for where each part comes from.
name: encinitas
title: Encinitas Community Park

# Local east-north-up frame: tangent point near the middle of the waypoint loop.
frame:
  lat0_deg: 33.0337
  lon0_deg: -117.2815

# Date used for magnetic declination (WMM2025 covers 2025-2030 only; the trials were in 2019, and
# declination there drifts by under 0.1 deg/year, so a date inside the model's life is used).
date: 2025-06-01

raster_resolution_m: 0.1     # top-down raster cell: a 160x120 camera sees ~2-3 cm/px at 1 m, 0.1 m is a compromise
gps_resolution_m: 1.0        # GPS-quality field cell; zones vary over tens of metres
margin_m: 15.0               # background terrain drawn this far beyond the outermost feature

default_terrain: grass       # the park is mostly mown turf between its paths

# Terrain classes. rolling_resistance: dimensionless coefficient Crr (force = Crr * m * g).
# max_speed_mps: top speed the robot reaches on the surface. turn_efficiency: fraction of the
# commanded yaw rate a skid-steer base achieves (lateral wheel scrub resists turning more on soft
# ground). slip: longitudinal wheel slip, fraction of wheel speed lost. speed_factor: fraction of
# the paved speed kept (assumed); the robot's calibrated surface_loss_scale (bt_nav/worlds/robot.yaml)
# multiplies each surface's loss 1 - speed_factor, keeping their ratios (docs/calibration.md).
terrain_classes:
  sidewalk:
    rolling_resistance: 0.015  # rubber tyres on concrete: 0.010-0.020 (Gillespie, Fundamentals of Vehicle Dynamics, 1992)
    max_speed_mps: 1.5         # assumed: the RC base at "fast" throttle (1700 us) on smooth paving
    turn_efficiency: 0.9       # assumed: little scrub resistance on hard, smooth ground
    slip: 0.02                 # assumed: a few percent on dry concrete
    speed_factor: 1.0          # paved ground: the pulse's full speed (the calibrated speed_scale is measured here)
  grass:
    rolling_resistance: 0.08   # small wheels on mown turf: published range ~0.05-0.10 (e.g. Wong, Theory of Ground Vehicles); value assumed within it
    max_speed_mps: 1.0         # assumed: turf drag and bumps slow the base by about a third
    turn_efficiency: 0.55      # assumed: skid-steer scrub on grass roughly halves the achieved yaw rate
    slip: 0.08                 # assumed: Wong reports ~5-15 % slip for wheels on firm soil under moderate pull
    speed_factor: 0.75         # assumed: turf drag and bumps on 120 mm wheels; 5x the paved rolling resistance
  rough:
    rolling_resistance: 0.15   # loose mulch/dirt: ~0.1-0.3 for loose soil or sand (Wong); value assumed
    max_speed_mps: 0.7         # assumed
    turn_efficiency: 0.45      # assumed
    slip: 0.15                 # assumed
    speed_factor: 0.55         # assumed: loose mulch, 10x the paved rolling resistance
  slope:
    rolling_resistance: 0.10   # assumed: grass bank, a little worse than level turf (slope work is counted separately from elevation)
    max_speed_mps: 0.8         # assumed
    turn_efficiency: 0.5       # assumed
    slip: 0.12                 # assumed
    speed_factor: 0.7          # assumed: grass bank (the grade's own slow-down comes on top)

# Encinitas is "relatively flat" (paper): a level ground plane.
elevation:
  model: flat
  base_m: 70.0                 # assumed: approximate height of the park above sea level from public maps

# Open-sky smartphone GPS. sigma_m is the standard deviation of the slowly varying (Gauss-Markov)
# error per axis (east and north each), so the horizontal RMS error is sqrt(2) * sigma_m.
gps:
  sigma_m: 2.0                 # van Diggelen & Enge 2015 (ION GNSS+): ~4.9 m 95 % horizontal in open sky; 4.9 / 2.45 = 2.0 m per axis
  tau_s: 30.0                  # assumed: open-sky phone errors decorrelate over tens of seconds (satellite geometry, multipath)
  white_sigma_m: 0.5           # assumed: phone fixes are Kalman-filtered, so fix-to-fix jitter is small next to the bias
  dropout_rate_hz: 0.0         # assumed: no outages under open sky
  hold_prob: 0.02              # assumed: a phone occasionally repeats the previous fix

# Local compass deviations (metal, buried cables). deviation_deg falls to zero at radius_m.
compass_interference:
  - name: skate park rails and light poles
    lat_deg: 33.0332221
    lon_deg: -117.2807614
    radius_m: 8.0
    deviation_deg: 12.0        # assumed: steel within a few metres deflects a phone magnetometer by ~10-20 deg

default_route: encinitas_community_park

# Start poses: 4 m before WP1 along the sidewalk, facing WP1 (heading clockwise from true north).
starts:
  encinitas_community_park:
    lat_deg: 33.0337486
    lon_deg: -117.2811263
    heading_deg: 324.7
  encinitas_community_park_paper_spacing:   # the lab route's start: the same first waypoint
    lat_deg: 33.0337486
    lon_deg: -117.2811263
    heading_deg: 324.7
