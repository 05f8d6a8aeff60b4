<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile of the project's scripts (scripts/env.sh points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless it is already set).

  Why: a participant announces itself 5 times in its first 0.5 s and then every
  leaseAnnouncement period (Fast DDS default 3 s). A participant that starts later
  than another was often matched only at the older one's next periodic announcement:
  1.3 s apart, a publisher waited about 2.2 s for its subscriber in 5 of 10 tries here
  (benchmarks/discovery.py), and every run of the main job waited about 2.5 s for it.
  With a 0.2 s announcement period the wait is at most about 0.2 s.

  Nothing else changes: the transports, ports and the LOCALHOST discovery range
  (ROS_AUTOMATIC_DISCOVERY_RANGE, applied by rmw_fastrtps) are as without the file.
  Cost: one participant announcement per 0.2 s per known peer (a few hundred bytes).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="gimbal_fast_discovery" is_default_profile="true">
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
</profiles>
