# The simulated robot's calibrated parameters (bt_nav.sim.robot_file; every other RobotConfig
# field keeps its documented default), on the lab routes. Written by:
#   bt-nav experiment calibrate --seeds 20 --routes lab
# which solved, over the same seeds at every evaluation (Gauss-Seidel rounds of Brent's method,
# 3 round(s), 35 evaluations):
#   Aldrich, road following: mean course time = 400 s for speed_scale: 396.9 s [386.5, 407.2] over 20 complete trials at 0.8735
#   Aldrich, high 5-HT: mean course time = 361 s for surface_loss_scale: 364.1 s [359.1, 369.0] over 80 complete trials at 0.404
# Fast pulse on paving: 0.742 m/s; each unpaved surface loses 0.404 times its
# assumed share of that speed (docs/calibration.md). Nothing else is fitted.
speed_scale: 0.8735
surface_loss_scale: 0.404
calibrated_on: lab
