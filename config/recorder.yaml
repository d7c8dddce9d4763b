# The recorder node (mixadv_ros.nodes.recorder): contract topics + /weights -> rosbag2.
# `recorder --help` describes each parameter.
/recorder:
  ros__parameters:
    cells: ["/cell0"]
    output: ""
    storage: sqlite3              # sqlite3 | mcap
    camera_stream: true
    flush_period: 0.25            # s; a SIGKILL loses about this much, then `reindex BAG`
