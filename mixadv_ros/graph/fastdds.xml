<?xml version="1.0" encoding="UTF-8" ?>
<!-- mixadv_ros's Fast DDS profile (mixadv_ros.graph.transport): every data writer sends
     a heartbeat every 0.1 s instead of Fast DDS's default 3 s. A reliable reader asks
     for a lost sample again only when a heartbeat tells it what it missed, and a writer
     learns that a sample arrived from the acknowledgement that answers one; with the
     default a single lost datagram holds a topic up for up to 3 s (and a recorder
     killed in that time loses all of it). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <publisher profile_name="mixadv_ros_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </publisher>
</profiles>
