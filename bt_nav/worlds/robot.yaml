# The simulated robot's calibrated parameters (bt_nav.sim.robot_file; every other RobotConfig
# field keeps its documented default), on the lab routes. Written by:
#   bt-nav experiment calibrate --seeds 10 --routes lab
# which solved, over the same seeds at every evaluation (Gauss-Seidel rounds of Brent's method,
# 2 round(s), 27 evaluations):
#   Aldrich, road following: mean course time = 400 s for speed_scale: 395.8 s [384.4, 407.2] over 10 complete trials at 0.8323
#   Aldrich, high 5-HT: mean course time = 361 s for surface_loss_scale: 361.0 s [351.5, 370.5] over 40 complete trials at 0.1496
# Fast pulse on paving: 0.707 m/s; each unpaved surface loses 0.1496 times its
# assumed share of that speed (docs/calibration.md). Nothing else is fitted.
speed_scale: 0.8323
surface_loss_scale: 0.1496
