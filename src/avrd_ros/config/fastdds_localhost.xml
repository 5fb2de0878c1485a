<?xml version="1.0" encoding="UTF-8" ?>
<!--
  AVRD's Fast DDS profile (Fast DDS 2.14, rmw_fastrtps_cpp): every participant of a run talks over loopback only.

  Selected by FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2.x; FASTDDS_DEFAULT_PROFILES_FILE for 3.x), which
  avrd_bringup.isolation.ros_env sets for the runner and every node process, together with
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT: with LOCALHOST, rmw_fastrtps appends an "any address" unicast
  locator of its own, which opens sockets on 0.0.0.0 and on the external interface whatever this file says.

  * no builtin transports: UDPv4 only, restricted to 127.0.0.1 (the whitelist keeps every default locator there);
  * no shared-memory transport: a node killed outright (it dies with its runner by SIGKILL) would leave its
    segments in /dev/shm for good (0.5 MB each: 67 MB after a day of tests and soaks), and loopback UDP measured
    as fast for this graph (./avrd bench, multi: lockstep loop 2.8-3.7 s against 3.3-3.8 s with SHM);
  * discovery is unicast to 127.0.0.1: the metatraffic unicast list is set explicitly, so no multicast locator
    is created; up to 32 participants per domain are probed on loopback (a run has six: the runner and five
    nodes, more than Fast DDS's default of 4);
  * each participant announces itself 50 times at 10 Hz (5 s) after it is created, instead of Fast DDS's 5 times
    and then every 3 s: the node processes of a multi run come up over ~1 s, after the first ones' 5 initial
    announcements, and the graph then waited for a periodic one (2.7 s of each multi run spent matching; now
    ~0.1 s after the last node is up). The periodic announcement (3 s) is unchanged;
  * the ROS domain still separates runs (its ID sets the ports), the lock files of avrd_bringup.isolation
    hand the domains out.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>avrd_udp_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="avrd_loopback_only" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>avrd_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>50</count>
              <period><sec>0</sec><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
