<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the biped system (rmw_fastrtps_cpp, Fast DDS 2.14). Every biped process
  (the nodes, biped-walk, the recorder, the player, the tests) sets FASTRTPS_DEFAULT_PROFILES_FILE
  to this file before rclpy.init, unless the user set that variable or has a
  DEFAULT_FASTRTPS_PROFILES.xml in the working directory (biped_common.dds.use_fastdds_profiles).

  Reliable writers send a HEARTBEAT every 100 ms instead of Fast DDS's default 3 s. A sample
  lost on its way (a starved reader's shared-memory port full) is repaired only after a
  heartbeat; at 1 kHz a keep-last writer of depth 1000 holds a sample for 1 s, so with 3 s
  heartbeats a recorder on a loaded machine could lose it for good, or end its drain (0.5 s of
  quiet) before the repair (seen in the recorder's own test under load: one /gait_phase sample
  of 2000 lost; the last few hundred messages of some topics missing). 100 ms is well inside
  that second.
  Only the timing of the reliability protocol changes; the ROS QoS of every topic stays.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="biped_default_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
    <publisher profile_name="biped_default_publisher" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </publisher>
  </profiles>
</dds>
