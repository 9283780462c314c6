<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS participant profile: quick initial announcements, so discovery on localhost
     takes ~0.3 s instead of up to ~3 s (shared notes/ros2_wheels.md, section 1). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="fast_announce" is_default_profile="true">
    <rtps><builtin><discovery_config>
      <leaseDuration><sec>10</sec></leaseDuration>
      <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
      <initialAnnouncements><count>10</count><period><sec>0</sec><nanosec>100000000</nanosec></period></initialAnnouncements>
    </discovery_config></builtin></rtps>
  </participant>
</profiles>
