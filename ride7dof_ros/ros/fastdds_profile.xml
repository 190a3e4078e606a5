<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the ride7dof_sim process (ride7dof_ros/ros/participant.py): its participant
  does not match its own endpoints, so the road and forces it publishes as applied do not come
  back through its own command subscriptions on the same topics. Everything else is Fast DDS's
  default, as without a profile.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="ride7dof_sim" is_default_profile="true">
    <rtps>
      <propertiesPolicy>
        <properties>
          <property>
            <name>fastdds.ignore_local_endpoints</name>
            <value>true</value>
          </property>
        </properties>
      </propertiesPolicy>
    </rtps>
  </participant>
</profiles>
