<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Opt-in Fast DDS profile: participants announce themselves every 0.3 s instead of 3 s.

  Measured here (python -m bench startup, 11 runs of each case): with Fast DDS's defaults,
  6 of 11 restarts of sihd_node against a long-running participant matched only at that
  participant's next announcement, 1.6-3.6 s after the start (a bare rclpy subscriber: 9 of
  11), and 2 of 22 first starts beside a fresh robot-side process, 3.6-3.9 s; with this
  profile in every process, every one of 22 starts gave its first estimate within 0.9 s
  (1.2 s in an earlier run of 20).
  Use it for every ROS process on the host (it is read by each process that starts rclpy):

    export FASTRTPS_DEFAULT_PROFILES_FILE=$(ros2 pkg prefix sihd_ros)/share/sihd_ros/config/fastdds_quick_discovery.xml

  The cost is discovery traffic: each participant sends 10x as many announcements.
  sihd_node does not set it: the user's DDS configuration applies.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="sihd_quick_discovery" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>300000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
