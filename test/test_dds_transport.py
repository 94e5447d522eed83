"""The nodes keep Fast DDS shared memory out of their participant, unless the user chose."""
import os
import subprocess
import sys
import xml.etree.ElementTree as ElementTree

import pytest

from cover_planner.dds_transport import (LOOPBACK_UDP_PROFILE, loopback_udp_profile,
                                         participant_environment)

NAMESPACE = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'
DOMAIN = 146
PARTICIPANT = """
import rclpy
from std_msgs.msg import Float64
rclpy.init()
node = rclpy.create_node('profile_probe')
node.create_publisher(Float64, 'probe', 1)
node.destroy_node()
rclpy.shutdown()
print('participant up')
"""


def test_localhost_gets_the_loopback_udp_profile_and_hands_it_the_range():
    environment = participant_environment({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    assert environment['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    with open(environment['FASTRTPS_DEFAULT_PROFILES_FILE']) as profile:
        assert profile.read() == LOOPBACK_UDP_PROFILE


def test_deprecated_localhost_only_counts_as_localhost():
    environment = participant_environment({'ROS_LOCALHOST_ONLY': '1'})
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' in environment
    assert environment['ROS_LOCALHOST_ONLY'] == '0'


@pytest.mark.parametrize('environ', [{}, {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'},
                                     {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT'}])
def test_network_discovery_keeps_its_range_and_drops_shared_memory(environ):
    assert participant_environment(environ) == {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}


@pytest.mark.parametrize('environ', [
    {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'FASTRTPS_DEFAULT_PROFILES_FILE': '/x.xml'},
    {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'FASTDDS_BUILTIN_TRANSPORTS': 'SHM'},
    {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'},
    {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF'},
])
def test_a_users_own_choice_is_left_alone(environ):
    assert participant_environment(environ) == {}


def test_profile_is_loopback_udp_only():
    root = ElementTree.fromstring(LOOPBACK_UDP_PROFILE)
    assert [t.text for t in root.iter(f'{NAMESPACE}type')] == ['UDPv4']
    assert root.find(f'.//{NAMESPACE}useBuiltinTransports').text == 'false'
    addresses = {a.text for a in root.iter(f'{NAMESPACE}address')}
    assert addresses == {'127.0.0.1'}


def test_profile_file_is_rewritten_when_stale():
    path = loopback_udp_profile()
    with open(path, 'w') as stale:
        stale.write('<profiles/>')
    assert loopback_udp_profile() == path
    with open(path) as profile:
        assert profile.read() == LOOPBACK_UDP_PROFILE


def test_fast_dds_accepts_every_element_of_the_profile():
    """Fast DDS logs a profile it cannot parse and carries on with its defaults (shared
    memory, 3 s announcements): a participant started with it must log no parser error."""
    environ = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    for name in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE',
                 'FASTDDS_BUILTIN_TRANSPORTS', 'RMW_FASTRTPS_USE_QOS_FROM_XML'):
        environ.pop(name, None)
    environ.update(participant_environment(environ))
    run = subprocess.run([sys.executable, '-c', PARTICIPANT], env=environ, capture_output=True,
                         text=True, timeout=60)
    log = run.stdout + run.stderr  # Fast DDS logs its errors on stdout
    assert run.returncode == 0 and 'participant up' in run.stdout, log
    assert 'XMLPARSER' not in log and 'Error' not in log, log
