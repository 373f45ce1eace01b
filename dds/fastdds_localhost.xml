<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Keep all DDS traffic of the TOP graph on this machine.
  Loaded through FASTRTPS_DEFAULT_PROFILES_FILE (the variable Fast DDS 2.14 reads; the
  venv's path hook sets it by default). Without it, Fast DDS binds every interface and
  multicasts discovery to the network.
  - UDPv4 restricted to 127.0.0.1, plus shared memory between local processes.
  - No builtin transports (they would add the external interfaces back).
  - Unicast discovery: initial peers and metatraffic on 127.0.0.1. maxInitialPeersRange
    covers up to 32 participants per domain (the default 4 would leave participants 5+
    unable to discover each other).
  - Writers announce what they hold (heartbeat) every 0.1 s instead of Fast DDS's 3 s: a
    reliable sample lost on the way (a shared-memory queue full while its reader is starved
    of CPU) is re-sent within 0.1 s, so a lockstep tick or a stopping recorder's drain does
    not wait seconds for it.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>top_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>top_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="top_localhost" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>top_udp_loopback</transport_id>
          <transport_id>top_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>

    <data_writer profile_name="top_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
