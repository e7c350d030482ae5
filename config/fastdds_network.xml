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
        <!-- 1 MiB socket buffers (the kernel caps them at net.core.rmem_max/wmem_max; 208 KiB by
             default): a Python node busy for a few ms while 100 Hz topics arrive drops fewer datagrams -->
        <sendBufferSize>1048576</sendBufferSize>
        <receiveBufferSize>1048576</receiveBufferSize>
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

    <!-- Reliable writers (every ROS 2 publisher with the default QoS): a heartbeat every 100 ms
         instead of Fast DDS's 3 s. Over UDP a datagram can be lost (a receive buffer that overflows
         on a loaded host); a reliable reader then holds every later sample back until the writer's
         next heartbeat lets it ask for the lost one. With 3 s, a recorder's topic stood still for
         seconds and its tail was lost when the writer's node stopped first. -->
    <data_writer profile_name="uav_payload_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
