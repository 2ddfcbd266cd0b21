# yaml-language-server: $schema=../docs/mission.schema.json
# Aldrich Park loop of the road-following trials, high serotonin; GPS is biased near the first waypoints.
# Route: 'aldrich_road_following' of world 'aldrich' (bt_nav/worlds/waypoints.csv, the lab's own routes).
mission:
  name: aldrich_high
  description: "Aldrich Park loop of the road-following trials, high serotonin; GPS is biased near the first waypoints."
world: aldrich
route:
  world_route: aldrich_road_following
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
