# rgf_player: replays a rosbag2 MCAP bag (ROS parameter file).
/**/rgf_player:
  ros__parameters:
    bag: ""                       # bag directory or .mcap file (required); import mode: FILE.mf4 or "angle.csv,cycle.csv"
    channel_map: ""               # import mode: channel map (path or name in config/exchange/, e.g. kibox_like)
    rate: 1.0                     # 1 = original timing, 2 = twice as fast, 0 = as fast as possible
    loop: false
    max_loops: 0                  # passes when looping, 0 = forever
    topics: [""]                  # include filter, glob patterns; [""] = all
    exclude_topics: [/diagnostics, /rosout]   # not replayed (they describe the recording session)
    wait_for_subscribers: 1       # matched subscriptions per topic before playback starts
    wait_timeout_s: 10.0          # ... waiting at most this long, s
    queue_depth: 5000             # publisher depth, messages
    start_delay_s: 0.0            # extra wait after subscribers matched, s
    exit_when_done: true          # standalone executable ends after the last message
    ack_timeout_s: 10.0           # then waits at most this long for every reliable subscriber's acknowledgement, s
    diagnostics_period_s: 1.0     # /diagnostics period, s
