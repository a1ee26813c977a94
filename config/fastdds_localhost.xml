<?xml version="1.0" encoding="UTF-8" ?>
<!--
  nurbs_cnc: keep every DDS packet on this machine.

  Applied to every participant the project starts (FASTRTPS_DEFAULT_PROFILES_FILE, set by
  nurbs_cnc.ros.environment). Builtin transports are off; data goes through shared memory or
  UDPv4 bound to 127.0.0.1; discovery is unicast to 127.0.0.1 only (no multicast). To run across
  several machines, point FASTRTPS_DEFAULT_PROFILES_FILE at a profile of your own (see README).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>nurbs_cnc_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>nurbs_cnc_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- Unicast discovery probes participant ids 0..N-1 on 127.0.0.1. The default N = 4
             hides the fifth participant on a host; a launched graph has a dozen. -->
        <maxInitialPeersRange>64</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="nurbs_cnc_localhost" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>nurbs_cnc_shm</transport_id>
          <transport_id>nurbs_cnc_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
