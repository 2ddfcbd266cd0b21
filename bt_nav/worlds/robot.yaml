# The simulated robot's calibrated parameters (bt_nav.sim.robot_file; every other RobotConfig
# field keeps its documented default), on the lab routes. Written by:
#   bt-nav experiment calibrate --seeds 20 --routes lab
# which solved, over the same seeds at every evaluation (Gauss-Seidel rounds of Brent's method,
# 3 round(s), 31 evaluations):
#   Aldrich, road following: mean course time = 400 s for speed_scale: 402.2 s [391.5, 412.9] over 20 complete trials at 0.877
#   Aldrich, high 5-HT: mean course time = 361 s for surface_loss_scale: 378.2 s [344.9, 411.5] over 80 complete trials at 0.3548
# Fast pulse on paving: 0.745 m/s; each unpaved surface loses 0.3548 times its
# assumed share of that speed (docs/calibration.md). Nothing else is fitted.
speed_scale: 0.877
surface_loss_scale: 0.3548
