<?xml version="1.0" encoding="UTF-8" ?>
<!-- A participant that announces a 2 s lease (Fast DDS's default is 20 s): killed without a goodbye,
     it leaves the other participants' ROS graph 2 s later. Used for the process a test kills. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="short_lease" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration>
            <sec>2</sec>
          </leaseDuration>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
