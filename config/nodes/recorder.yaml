# rgf_recorder: rosbag2 MCAP recorder of raw CDR (ROS parameter file).
/**/rgf_recorder:
  ros__parameters:
    output_dir: ""                # "" = bags/tmp of the checkout (gitignored)
    bag_name: ""                  # "" = rgf_<UTC date>_<time>; one plain name (no '/', no '..')
    topics: [rgf/pressure, rgf/averages, rgf/window, rgf/estimate, rgf/realtime, diagnostics]  # relative: in the namespace
    discover_prefixes: [""]       # further topics picked up by a graph scan: [""] = none (only `topics`), [/] = all; relative ones (rgf/) in the namespace
    discover_period_s: 0.5        # graph scan period, s
    record_diagnostics: true
    queue_depth: 2000             # subscription depth per topic, messages
    chunk_bytes: 262144           # open chunk written when this big, bytes ...
    chunk_interval_s: 0.5         # ... or this old, s: the most a SIGKILL loses
    max_file_bytes: 0             # split the bag at this file size, bytes (0 = never)
    max_file_duration_s: 0.0      # split the bag after this much log time, s (0 = never)
    zstd: true                    # zstd-compress MCAP chunks (rosbag2, mcap and rosbags readers decode them; noisy float traces shrink little)
    retention_max_bags: 0         # keep at most this many complete bags in output_dir, oldest deleted first (0 = unlimited)
    retention_max_bytes: 0        # ... and at most this many bytes of them, bytes (0 = unlimited)
    on_write_error: retry         # disk fault (ENOSPC, EIO, directory gone): retry = new bag <bag_name>_r<k>, stop = stay stopped
    retry_period_s: 5.0           # s between attempts to start a new bag after a disk fault
    diagnostics_period_s: 1.0     # /diagnostics period, s
