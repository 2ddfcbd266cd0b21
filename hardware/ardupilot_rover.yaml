# yaml-language-server: $schema=../docs/hardware.schema.json
# An ArduPilot Rover (Pixhawk-class board running Rover 4.x) as the motor board: bt_nav's throttle and
# steering pulses go out as RC overrides in MANUAL mode, and the autopilot's own GPS, compass (a true
# heading: ArduPilot applies the declination itself) and rangefinders feed the tree. Connect over USB
# (/dev/ttyACM0, baud ignored), a telemetry radio (/dev/ttyUSB0 at SERIALn_BAUD) or a network link
# (tcp:192.168.4.1:5760 on a WiFi bridge; udpin:0.0.0.0:14550 when the vehicle sends to the laptop).
# Before the first run set the parameters in docs/hardware.md ("ArduPilot rovers"): RCMAP_*, RC_OVERRIDE_TIME,
# FS_GCS_ENABLE, SYSID_MYGCS and the rangefinder orientations. Check with
#   bt-nav doctor --hardware hardware/ardupilot_rover.yaml
# and try the whole path without a vehicle: bt-nav mavlink-sim --port 5760, then run with
#   motors: {mavlink: "tcp:127.0.0.1:5760"}
description: ArduPilot Rover over MAVLink, its own GPS, compass and three rangefinders
motors:
  mavlink: /dev/ttyACM0
  baud: 115200
  steering_channel: 1        # RCMAP_ROLL (ArduPilot Rover's default)
  throttle_channel: 3        # RCMAP_THROTTLE
  on_exit: disarm            # or hold
  navigation: tree           # tree: bt_nav steers in MANUAL; autopilot: GUIDED to each target
gps: mavlink
heading: mavlink
sonar: mavlink               # DISTANCE_SENSOR facing forward-left, forward, forward-right
