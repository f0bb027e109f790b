<?xml version="1.0" encoding="UTF-8" ?>
<!-- SPDX-License-Identifier: Apache-2.0
     driver_sim: Fast DDS participant profile for localhost-only runs
     (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST). The experiment runner and the tests point
     FASTRTPS_DEFAULT_PROFILES_FILE at this file: the UDP transport may use only the loopback
     interface, and the discovery and user-data locators (the RTPS well-known ports) are bound
     to 127.0.0.1 instead of 0.0.0.0, so they cannot be reached from the network. Shared memory
     carries data between processes on this machine. Participants without this profile (a
     user's ros2 CLI or RViz on the same domain) still discover these nodes over localhost. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>driver_sim_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>driver_sim_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="driver_sim_localhost" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>driver_sim_udp_loopback</transport_id>
        <transport_id>driver_sim_shm</transport_id>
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
</profiles>
