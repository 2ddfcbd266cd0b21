# yaml-language-server: $schema=../docs/hardware.schema.json
# The paper's robot: a skid-steer chassis whose RC throttle and steering an IOIO-OTG board drives over
# Bluetooth serial, three ultrasonic sonars on the board, and an Android phone in portrait on the
# robot's front (back camera looking forward) running two stock apps from F-Droid / Play:
#   SensorServer (umer0586) on port 8080: GPS and the rotation vector (compass);
#   IP Webcam (or DroidCam) on port 8081: the camera as an MJPEG stream, for road following.
# Pair the board first (`bluetoothctl`, then `rfcomm bind /dev/rfcomm0 <board MAC>`); put the phone
# and the laptop on the same network and write the phone's address below. docs/hardware.md has the
# wiring, the apps' settings and a first-run checklist; check it all with
#   bt-nav doctor --hardware hardware/paper_robot.yaml
description: IOIO-OTG skid-steer robot with an Android phone (SensorServer + IP Webcam), as in the paper
motors: {ioio: /dev/rfcomm0}              # throttle on pin 3, steering on pin 4 (the lab's wiring)
sonar: ioio                               # left, centre, right sonars on pins 42, 43, 44
gps: {sensorserver: "ws://192.168.1.20:8080"}
heading: {sensorserver: "ws://192.168.1.20:8080", mount: upright}
camera: {opencv: "http://192.168.1.20:8081/video"}
