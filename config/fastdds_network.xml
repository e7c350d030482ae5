<?xml version="1.0" encoding="UTF-8"?>
<!--
  The suite's Fast DDS participant across hosts (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET): UDP on every
  interface, no shared memory. Discovery is rmw_fastrtps's for SUBNET (multicast, plus ROS_STATIC_PEERS).
  Why no shared memory: see fastdds_localhost.xml (a participant joining the host stalled every
  publish of the suite's processes for up to 0.34 s).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>uav_payload_udp</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="uav_payload_network" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>uav_payload_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
