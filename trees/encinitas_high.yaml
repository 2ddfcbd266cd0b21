# yaml-language-server: $schema=../docs/mission.schema.json
# Encinitas Community Park, WP1-WP10, high serotonin (reward prior 0.95): the paper's patient robot.
# Route: 'encinitas_community_park' of world 'encinitas' (bt_nav/worlds/waypoints.csv, the lab's own routes).
mission:
  name: encinitas_high
  description: "Encinitas Community Park, WP1-WP10, high serotonin (reward prior 0.95): the paper's patient robot."
world: encinitas
route:
  world_route: encinitas_community_park
patience:
  serotonin: high
control:
  rate_hz: 10.0
  time_limit_s: 1800.0
tree:
  type: selector
  name: Mission
  memory: false
  children:
    - type: subtree
      file: subtrees/reflex.yaml
    - type: sequence
      name: Finish
      memory: false
      children:
        - type: mission_complete
        - type: stop
    - type: selector
      name: Navigate
      memory: false
      children:
        - type: sequence
          name: ReachTarget
          memory: false
          children:
            - type: patience_timeout
              child:
                type: go_to_waypoint
                arrival_radius_m: 20.0
                throttle: fast   # 1700 µs, as the lab's app drove (UCI-ABR/ABR_Saliency Main_activity)
            - type: advance_waypoint
        - type: choose_shortcut
