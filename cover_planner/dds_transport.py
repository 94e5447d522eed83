"""Keep Fast DDS shared memory out of a node's participant, so a peer that dies cannot stall it.

With shared memory, a process SIGKILLed while its listener holds the interprocess mutex of its
own port leaves that mutex locked; every later write to it waits out boost.interprocess's 1 s
lock timeout inside publish(), with the GIL held (bench/stall_repro.py, issue 7). UDP on the
loopback interface has no such shared lock. The same profile announces the participant more
often than Fast DDS's default, so a restarted peer is found within about a second
(bench/bench_rediscovery.py). Call participant_environment() and apply its result to
os.environ before rclpy.init(); what the user has chosen explicitly is left alone.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Mapping

# Under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, rmw_fastrtps 8.4 adds its own shared-memory
# transport over any profile or FASTDDS_BUILTIN_TRANSPORTS. So this profile does what LOCALHOST
# does (unicast discovery to 127.0.0.1, no multicast) and the range is handed to it (SUBNET).
LOOPBACK_UDP_PROFILE = """<?xml version="1.0" encoding="UTF-8"?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <!-- as rmw_fastrtps does under LOCALHOST: discover up to 32 processes on this host -->
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="loopback_udp" is_default_profile="true">
    <rtps>
      <builtin>
        <!-- a participant that starts while its peers are busy can miss all five default
             announcements (100 ms apart) and then waits for the periodic one, every 3 s:
             announce for 1 s at start, then every second (bench/bench_rediscovery.py) -->
        <discovery_config>
          <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          <initialAnnouncements>
            <count>10</count>
            <period><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      <userTransports><transport_id>loopback_udp</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
"""

# Any of these means the user configures Fast DDS themselves.
USER_CHOICES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE',
                'FASTDDS_BUILTIN_TRANSPORTS', 'RMW_FASTRTPS_USE_QOS_FROM_XML')


def discovery_range(environ: Mapping[str, str]) -> str:
    """The automatic discovery range rcl will use: LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT."""
    chosen = environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '').upper()
    if chosen:
        return chosen
    return 'LOCALHOST' if environ.get('ROS_LOCALHOST_ONLY') == '1' else 'SUBNET'


def loopback_udp_profile() -> str:
    """Path of LOOPBACK_UDP_PROFILE written to the temporary directory (rewritten if damaged);
    the name carries a hash of the text, so two versions of the package never share a file."""
    digest = hashlib.sha256(LOOPBACK_UDP_PROFILE.encode()).hexdigest()[:12]
    path = os.path.join(tempfile.gettempdir(),
                        f'cover_planner_loopback_udp_{os.getuid()}_{digest}.xml')
    try:
        with open(path) as existing:
            if existing.read() == LOOPBACK_UDP_PROFILE:
                return path
    except OSError:
        pass
    with tempfile.NamedTemporaryFile('w', dir=os.path.dirname(path), delete=False) as out:
        out.write(LOOPBACK_UDP_PROFILE)
    os.replace(out.name, path)
    return path


def participant_environment(environ: Mapping[str, str]) -> dict[str, str]:
    """Variables to set before rclpy.init() so that the participant uses UDP, not shared memory."""
    if environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') != 'rmw_fastrtps_cpp':
        return {}
    if any(name in environ for name in USER_CHOICES):
        return {}
    scope = discovery_range(environ)
    if scope == 'LOCALHOST':
        chosen = {'FASTRTPS_DEFAULT_PROFILES_FILE': loopback_udp_profile(),
                  'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
        if 'ROS_LOCALHOST_ONLY' in environ:
            # the deprecated ROS_LOCALHOST_ONLY=1 would put LOCALHOST (and shared memory)
            # back; rcl warns whenever it is set at all, so it is not added otherwise
            chosen['ROS_LOCALHOST_ONLY'] = '0'
        return chosen
    if scope in ('SUBNET', 'SYSTEM_DEFAULT'):
        return {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
    return {}
