# Parameters of the planner node (coroute planner / `planner` console script).
# Use: coroute planner --params-file config/planner.yaml   (or: planner --ros-args --params-file ...)
coroute_planner:
  ros__parameters:
    method: drl                    # live; registry method; falls back to greedy-construct if unavailable
    samples: 1024                  # live; 1..100000
    replan_time_budget: 2.0        # live; wall seconds a replan may take (0.05..600)
    model: ""                      # live; drl model file, empty: models/coroute_drl.pt
    frame_id: map                  # read-only
    instance_file: ""              # read-only; coroute.instance/1 file, empty: use scenario
    scenario: U45G15-uniform-s0    # read-only; UxGy[-uniform|gaussian|rayleigh][-sSEED]
    map_file: ""                   # read-only; roads file the scenario is generated on (docs/MAPS.md), empty: the paper's roads
    uavs: 2                        # read-only; initial team for a scenario
    ugvs: 1
    uav_speed: 10.0                # read-only; vehicle parameters of a scenario (docs/PROBLEM.md section 2)
    ugv_speed: 4.5
    uav_battery_j: 287700.0
    uav_power_w: 198.599
    recharge_s: 900.0
    recharge_model: fixed          # fixed (the paper's) or linear (recharge_s x the fraction to refill)
    recharge_min_s: 0.0            # shortest recharge under the linear model
    uav_altitude: 50.0             # live; z of UAV path poses in flight (display only)
    status_period: 1.0             # seconds between periodic status messages
    state_file: ""                 # read-only; persist the mission here, resume from it at start
    lost_timeout: 0.0              # live; wall seconds of silence before an agent is lost (0: off)
    battery_reserve: 0.03          # live; the least share of the UAV battery every landing keeps (0..0.499; docs/ROS.md)
    watch: true                    # live; replan between recharge events when a landing is predicted low or late
    reserve_alarm: 0.02            # live; ... low: predicted to land with less than this share of the battery
    max_delay_s: 120.0             # live; ... late: predicted to land this many mission seconds behind the plan
    learn_world: true              # live; replan from the fleet's report and the measured vehicles
    energy_margin: 0.1             # live; plans draw this share more per metre until the noise is measured
