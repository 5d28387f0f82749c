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
  Reliable writers hold a sample sent as "underway" for 50 ms (nackSupressionDuration) instead
  of Fast DDS's default 0. After each send to a reliable reader in another process the writer
  restarts that reader's suppression timer, and a timer that is not running wakes the
  participant's event thread: with 0 ms it expires at once, so every sample cost ~2.5 wake-ups
  of that thread and its mutex, which made a reliable recorder cost the 3-process walk ~17 % of
  its speed (docs/performance.md). With 50 ms the timer is still running for the samples that
  follow and the thread wakes ~0.1 times a sample (tests/test_fastdds_profile.py). Its only
  other effect: a NACK for a sample sent less than 50 ms ago is ignored, so a lost sample is
  repaired after the next heartbeat instead of this one, within 200 ms instead of 100, far
  inside the writers' 1 s of history.
  Only the timing of the reliability protocol changes; the ROS QoS of every topic stays.

  Participants re-announce themselves every 200 ms instead of Fast DDS's default 3 s. After
  its first few quick announcements a participant announces itself only once a period, and
  an announcement missed at start-up waited for the next one: with two nodes started at once
  and a third 0.5 s later (as biped-walk starts them), 3 of 6 tries matched after 3.5 s or
  more than 20 s, and 5 of 8 walks took 3.2 s longer to start (2.3-2.5 s against 5.5-5.8 s
  for a 1 s walk; recording, 3.0-3.1 s against 3.3-6.1 s). With 200 ms every try matched
  within 0.75 s (tests/test_fastdds_profile.py). A DATA(p) is a few hundred bytes on the
  loopback interface: five a second per participant cost nothing next to the loop's 1 kHz.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="biped_default_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>200000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="biped_default_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
        <nackSupressionDuration>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </nackSupressionDuration>
      </times>
    </data_writer>
    <publisher profile_name="biped_default_publisher" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
        <nackSupressionDuration>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </nackSupressionDuration>
      </times>
    </publisher>
  </profiles>
</dds>
