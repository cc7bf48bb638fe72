<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Opt-in Fast DDS profile: participants announce themselves every 0.3 s instead of 3 s.

  Measured here (python -m bench startup): with Fast DDS's defaults a node sometimes matched
  the robot side only at that side's next announcement, 1.5-3.9 s after its start, also a bare
  rclpy subscriber; with this profile in every process, no start took longer than 1.2 s.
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
