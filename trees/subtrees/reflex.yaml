# yaml-language-server: $schema=../../docs/mission.schema.json
# The sonar obstacle reflex (docs/design.md#the-robot): while a sonar reads under 10 inches, stop or swerve.
description: Obstacle reflex; included by every shipped mission as its highest-priority branch.
tree:
  type: sequence
  name: ObstacleReflex
  memory: false
  children:
    - type: obstacle_ahead
      threshold_m: 0.254   # 10 inches
      clear_hold_s: 2.0    # keep the reflex 2 s after the sonars clear, driving past the obstacle
    - type: avoid_obstacle
      threshold_m: 0.254
      clear_hold_s: 2.0
