# yaml-language-server: $schema=../docs/hardware.schema.json
# A robot with no phone: a dual-antenna GNSS receiver (u-blox ZED-F9P pair, Septentrio mosaic-H,
# Unicore UM982, ...) on USB gives the fixes (GGA/RMC) and a true heading (HDT or THS), so no
# magnetic declination is added and no magnetometer is needed; the IOIO-OTG board drives the motors
# and reads the three sonars. Enable HDT (or THS) output on the receiver at 1 Hz or faster, with
# GGA and RMC, at the baud rate below. With gpsd running, use `gps: {gpsd: "socket://127.0.0.1:2947"}`
# and `heading: {gpsd: ...}` instead (gpsd's ATT heading). Check with
#   bt-nav doctor --hardware hardware/nmea_gnss_compass.yaml
description: IOIO-OTG robot with a dual-antenna GNSS compass over NMEA
motors: {ioio: /dev/rfcomm0}
sonar: ioio
gps: {nmea: /dev/ttyACM0, baudrate: 115200}
heading: {nmea: /dev/ttyACM0, baudrate: 115200, offset_deg: 0.0}   # robot heading minus antenna baseline's
