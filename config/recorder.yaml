# The recorder node (mixadv_ros.nodes.recorder): contract topics + /weights -> rosbag2.
/recorder:
  ros__parameters:
    cells: ["/cell0"]             # namespaces of the cells to record
    output: ""                    # bag directory to create; "" = ./rosbag2_<date>-<time>
    storage: sqlite3              # sqlite3 | mcap
    camera_stream: true           # also record camera/image_raw (every rendered frame)
