<?xml version="1.0" encoding="UTF-8"?>
<!-- A 16 MB shared-memory segment so that 640x480 images pass between processes at camera rate
     (with the default segment, large frames fall back to fragmented UDP and best-effort loses them). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>shm_16mb</transport_id>
      <type>SHM</type>
      <segment_size>16777216</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="snare_ros_participant" is_default_profile="true">
    <rtps>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports>
        <transport_id>shm_16mb</transport_id>
        <transport_id>udp</transport_id>
      </userTransports>
    </rtps>
  </participant>
  <!-- Segmented views in datagrams that fit one Ethernet frame: over a lossy link one lost packet then costs
       one RTPS fragment to repair, not a 64 KB datagram of ~44 IP fragments. Camera frames keep large
       messages (shared memory on the robot's host). -->
  <data_writer profile_name="/snare/objects">
    <propertiesPolicy>
      <properties>
        <property>
          <name>fastdds.max_message_size</name>
          <value>1400</value>
        </property>
      </properties>
    </propertiesPolicy>
  </data_writer>
</profiles>
