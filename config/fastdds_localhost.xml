<?xml version="1.0" encoding="UTF-8"?>
<!--
  The suite's Fast DDS participant on one host: UDP on the loopback interface only, no shared memory.

  Why not shared memory: a participant that first sends to a new participant opens that participant's
  shared-memory port and checks its listeners (Fast DDS 2.14, SharedMemGlobal::Port::healthy_check). The
  check sleeps a third of the new port's healthy_check_timeout_ms (1000 ms by default: 333 ms) when a
  listener has not yet answered the port's watchdog, and it runs inside the participant's send lock, so
  every publish of the process waits too. So each `ros2 topic echo`, `ros2 param set`, RViz or recorder
  that joins the domain stalled the 100 Hz loop for up to 0.34 s. Over UDP a newcomer costs a socket.

  Used by the project's launcher and launch file (uav_payload_bringup.middleware) for
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, the default: the same reach as rmw_fastrtps's LOCALHOST
  (unicast discovery to 127.0.0.1, no multicast, up to 32 participants), which cannot be combined
  with a profile (rmw_fastrtps then sets shared memory and UDP itself), so the nodes run with
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT and this file as FASTRTPS_DEFAULT_PROFILES_FILE.
  Observers need nothing: a `ros2 topic echo` with the defaults finds the suite over UDP.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>uav_payload_udp_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <!-- 1 MiB socket buffers (the kernel caps them at net.core.rmem_max/wmem_max; 208 KiB by
             default): a Python node busy for a few ms while 100 Hz topics arrive drops fewer datagrams -->
        <sendBufferSize>1048576</sendBufferSize>
        <receiveBufferSize>1048576</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="uav_payload_localhost" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>uav_payload_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
          <!-- A tool that joins with the defaults (`ros2 topic echo`, `ros2 node list`, the ros2 daemon)
               announces itself by multicast, which this participant does not listen to: it learns of
               the suite from the suite's own announcements to the loopback ports. Every 0.5 s instead
               of Fast DDS's 3 s, so that a command-line call finds the suite within its own wait
               (`topic echo` gave up with "does not appear to be published yet" with 3 s). -->
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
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
