# Parameters of the mock fleet node (coroute fleet / `fleet` console script).
# Use: coroute fleet --params-file config/fleet.yaml
coroute_mock_fleet:
  ros__parameters:
    speedup: 240.0          # live; simulated seconds per wall second (240: 4 h in a minute)
    rate_hz: 10.0           # clock, odometry, battery, fleet state rate (wall Hz)
    ack_timeout: 5.0        # wall seconds to wait for the planner's answer to a recharge event
    hold_timeout: 60.0      # wall seconds to hold the clock for an announced plan revision
    wait_for_plan: 120.0    # wall seconds to wait for the first plan
    out_dir: ""             # write executed_instance.json / executed_plan.json here at the end
    exit_on_complete: false
    frame_id: map
    uav_altitude: 50.0
    silent: ""              # comma-separated agents that stop publishing (lost-agent tests)
    dead: ""                # comma-separated agents that fail for good (stop moving; failure tests)
    state_file: ""          # persist the fleet's record here atomically and resume from it at start
    disturbance: none       # read-only; the world it plays: none, calm, windy, gusty [,NAME=VALUE...] (docs/ROS.md)
    disturbance_seed: 0     # read-only; the same seed plays the same world
