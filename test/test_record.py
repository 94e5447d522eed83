"""cover-record through ROS: what a test node publishes comes back, read by independent
readers (mcap + mcap-ros2-support, rosbags), with metadata.yaml as rosbag2 writes it; a bag
recorded from a synthetic move identifies its mode; a killed recorder loses at most the
last chunk; a `ros2 bag record -s mcap` folder is read by cover-identify."""
import json
import os
import secrets
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from mcap.reader import make_reader
from mcap.records import Message, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header

from cover_planner.ros import messages
from cover_planner.trajectory import PointTrajectory
from cover_sim.synthetic_move import DEFLECTION_NOISE, POSITION_NOISE, draw_mode, move
from test_identify import assert_within_bounds, json_mode

DOMAIN = 132
BIN = Path(sys.executable).parent
EPOCH_NS = 1_700_000_000 * 10**9
#: interface.md's QoS for each topic the recorder knows
STREAM = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
QOS = {
    'joint_states': STREAM,
    'cover/tip_deflection': STREAM,
    'cover/voltage_command': messages.NEWEST,
    'cover/joint_trajectory': messages.LATCHED,
    'cover/motion_status': messages.LATCHED,
    '/clock': QoSProfile(depth=10),
}
TYPES = {'joint_states': JointState, 'cover/tip_deflection': Vector3Stamped,
         'cover/voltage_command': Float64, 'cover/joint_trajectory': messages.JointTrajectory,
         'cover/motion_status': DiagnosticStatus, '/clock': Clock}


def env():
    return dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')


def stamp(ns):
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


class Talker:
    """A node of its own context publishing each topic with interface.md's QoS."""

    def __init__(self, topics=tuple(QOS)):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=DOMAIN)
        self.node = rclpy.create_node('talker', context=self.context)
        self.publishers = {t: self.node.create_publisher(TYPES[t], t, QOS[t]) for t in topics}

    def wait_for_recorder(self, topics, timeout=30.0):
        deadline = time.monotonic() + timeout
        while not all(self.publishers[t].get_subscription_count() for t in topics):
            assert time.monotonic() < deadline, 'the recorder never subscribed'
            time.sleep(0.05)

    def close(self):
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def record(folder, *topics):
    return subprocess.Popen([str(BIN / 'cover-record'), str(folder), *topics], env=env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(recorder, signum=signal.SIGINT):
    recorder.send_signal(signum)
    out, err = recorder.communicate(timeout=60)
    return recorder.returncode, out, err


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    """A synthetic move of a random mode published through ROS and recorded."""
    seed = secrets.randbits(32)
    rng = np.random.default_rng(seed)
    mode = draw_mode(rng)
    t, theta, q = move(*mode, rng, POSITION_NOISE, DEFLECTION_NOISE)
    stamps = [EPOCH_NS + round(s * 1e9) for s in t]
    folder = tmp_path_factory.mktemp('bags') / 'move'
    talker = Talker()
    points = PointTrajectory([0.0, 0.1, 0.2], [0.0, 1.0, 2.0], [0.0, 15.0, 0.0], [0.0, 0.0, 0.0])
    talker.publishers['cover/joint_trajectory'].publish(messages.to_message(points, 'cover_joint'))
    talker.publishers['cover/motion_status'].publish(
        DiagnosticStatus(name='controller', message='latched before the recorder started',
                         values=[KeyValue(key='state', value='idle')]))
    recorder = record(folder)
    try:
        talker.wait_for_recorder(QOS)
        voltages = rng.uniform(-24.0, 24.0, t.size)
        for k, ns in enumerate(stamps):
            talker.publishers['joint_states'].publish(JointState(
                header=Header(stamp=stamp(ns)), name=['cover_joint'], position=[float(theta[k])],
                velocity=[0.0], effort=[0.0]))
            tip = Vector3Stamped()
            tip.header.stamp = stamp(ns)
            tip.header.frame_id = 'cover_joint_tip'
            tip.vector.z = float(q[k])
            talker.publishers['cover/tip_deflection'].publish(tip)
            talker.publishers['cover/voltage_command'].publish(Float64(data=float(voltages[k])))
            talker.publishers['/clock'].publish(Clock(clock=stamp(ns)))
            time.sleep(0.0005)
        time.sleep(2.0)  # delivery, on a loaded machine
        result = stop(recorder)
    finally:
        if recorder.poll() is None:
            recorder.kill()
        talker.close()
    return dict(seed=seed, mode=mode, t=t, theta=theta, q=q, stamps=stamps, folder=folder,
                voltages=voltages, result=result)


def test_recorder_exits_0_and_says_where(recording):
    code, out, err = recording['result']
    assert code == 0, err
    assert str(recording['folder']) in out


def test_metadata_is_rosbag2s_with_counts_types_and_qos(recording):
    folder = recording['folder']
    info = yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] >= 5 and info['storage_identifier'] == 'mcap'
    [name] = info['relative_file_paths']
    assert name.endswith('.mcap') and (folder / name).is_file()
    n = len(recording['stamps'])
    topics = {x['topic_metadata']['name']: x for x in info['topics_with_message_count']}
    assert {k: v['message_count'] for k, v in topics.items()} == {
        '/joint_states': n, '/cover/tip_deflection': n, '/cover/voltage_command': n,
        '/clock': n, '/cover/joint_trajectory': 1, '/cover/motion_status': 1}
    assert info['message_count'] == 4 * n + 2
    for topic, cls in TYPES.items():
        meta = topics['/' + topic.lstrip('/')]['topic_metadata']
        assert meta['type'] == cls.__module__.split('.')[0] + '/msg/' + cls.__name__
        assert meta['serialization_format'] == 'cdr'
        [offered] = meta['offered_qos_profiles']
        qos = QOS[topic]
        assert offered['reliability'] == qos.reliability.name.lower()
        assert offered['durability'] == qos.durability.name.lower()
    with open(folder / name, 'rb') as f:
        times = [m.log_time for _, _, m in make_reader(f).iter_messages()]
    assert info['starting_time']['nanoseconds_since_epoch'] == min(times)
    assert info['duration']['nanoseconds'] == max(times) - min(times)


def decoded(folder):
    """(topic, schema, channel, ROS message) of every message, by mcap's own reader."""
    [path] = folder.glob('*.mcap')
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(c.topic, s, c, m) for s, c, _, m in reader.iter_decoded_messages()]


def test_mcap_reader_gets_back_what_was_published(recording):
    rows = decoded(recording['folder'])
    by_topic = {}
    for topic, schema, channel, message in rows:
        by_topic.setdefault(topic, []).append(message)
        assert channel.message_encoding == 'cdr' and schema.encoding == 'ros2msg'
    schema = next(s for t, s, _, _ in rows if t == '/joint_states')
    assert schema.name == 'sensor_msgs/msg/JointState'
    assert 'MSG: std_msgs/Header' in schema.data.decode()
    states = by_topic['/joint_states']
    assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in states] == \
        recording['stamps']
    assert [m.position[0] for m in states] == list(recording['theta'])
    tips = by_topic['/cover/tip_deflection']
    assert [m.vector.z for m in tips] == list(recording['q'])
    assert {m.header.frame_id for m in tips} == {'cover_joint_tip'}
    assert [m.data for m in by_topic['/cover/voltage_command']] == list(recording['voltages'])
    [trajectory] = by_topic['/cover/joint_trajectory']
    assert [p.positions[0] for p in trajectory.points] == [0.0, 1.0, 2.0]
    [status] = by_topic['/cover/motion_status']
    assert status.message == 'latched before the recorder started'


def test_rosbags_reader_sees_the_same_topics_and_counts(recording):
    with AnyReader([recording['folder']]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        clock = [reader.deserialize(raw, c.msgtype).clock for c, _, raw in
                 reader.messages([c for c in reader.connections if c.topic == '/clock'])]
    n = len(recording['stamps'])
    assert counts['/joint_states'] == counts['/clock'] == n
    assert [c.sec * 10**9 + c.nanosec for c in clock] == recording['stamps']


def test_identify_finds_the_recorded_mode(recording, tmp_path):
    plot = tmp_path / 'fit.png'
    process = subprocess.run([str(BIN / 'cover-identify'), str(recording['folder']), '--json',
                              '--plot', str(plot)], capture_output=True, text=True, timeout=120)
    assert process.returncode == 0, process.stderr
    found = json.loads(process.stdout)
    detail = f"seed {recording['seed']}, mode {recording['mode']}, found {found}"
    assert_within_bounds(json_mode(found), recording['mode'], detail)
    assert plot.stat().st_size > 10_000
    table = subprocess.run([str(BIN / 'cover-identify'), str(recording['folder'])],
                           capture_output=True, text=True, timeout=120).stdout
    snippet = yaml.safe_load(table.split('parameters: ')[1])
    assert snippet['mode_frequency'] == pytest.approx(found['mode_frequency_hz'], rel=1e-5)


def test_sigterm_closes_the_bag_too(tmp_path):
    talker = Talker(['cover/voltage_command'])
    recorder = record(tmp_path / 'bag', 'cover/voltage_command')
    try:
        talker.wait_for_recorder(['cover/voltage_command'])
        for k in range(50):
            talker.publishers['cover/voltage_command'].publish(Float64(data=float(k)))
            time.sleep(0.002)
        time.sleep(2.0)  # delivery, on a loaded machine
        code, _, err = stop(recorder, signal.SIGTERM)
    finally:
        if recorder.poll() is None:
            recorder.kill()
        talker.close()
    assert code == 0, err
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    assert info['rosbag2_bagfile_information']['message_count'] == 50
    assert [m.data for *_, m in decoded(tmp_path / 'bag')] == [float(k) for k in range(50)]


def test_a_killed_recorder_loses_at_most_the_last_chunk(tmp_path):
    """8 kB messages, so 1 MiB chunks hold about 130: 600 messages make four chunks."""
    talker = Talker(['joint_states'])
    recorder = record(tmp_path / 'bag', 'joint_states')
    count, width = 600, 1000
    try:
        talker.wait_for_recorder(['joint_states'])
        for k in range(count):
            talker.publishers['joint_states'].publish(
                JointState(name=['cover_joint'], position=[float(k)] * width))
            time.sleep(0.001)
        time.sleep(2.0)
        recorder.kill()
        recorder.wait(timeout=30)
    finally:
        talker.close()
    [path] = (tmp_path / 'bag').glob('*.mcap')
    kept, decode = [], None
    with open(path, 'rb') as f:
        try:
            for item in StreamReader(f).records:
                if isinstance(item, Schema):
                    decode = DecoderFactory().decoder_for('cdr', item)
                elif isinstance(item, Message):
                    kept.append(decode(item.data).position[0])
        except Exception:  # the truncated end of the file; what came before is what counts
            pass
    per_chunk = 2**20 // (8 * width) + 1
    assert count - per_chunk <= len(kept) < count
    assert kept == list(range(len(kept)))


@pytest.mark.parametrize('args, words', [
    (['{folder}'], 'exists already'),
    ([''], 'empty folder name'),
    (['{new}', 'bad topic'], "bad topic name 'bad topic'"),
    # valid as names, but rcl cannot resolve them ({{}} is format's escape of a brace)
    (['{new}', '/a//b'], "bad topic name '/a//b': topic name must not contain repeated '/'"),
    (['{new}', '{{foo}}/x'], "bad topic name '{foo}/x': unknown substitution: {foo}"),
    (['{new}', 'joint_states', '{{ns}}/x'], "bad topic name '{ns}/x'"),  # // in namespace /
    (['{new}', '--ros-args', '--bad'], "bad ROS arguments: ['--bad']"),
    (['{new}', '--ros-args', '--params-file', '{folder}/none.yaml'],
     "bad ROS arguments: Failed to parse ROS arguments: Couldn't parse params file"),
    (['{new}', '--ros-args', '-r', '__ns:=bad'],
     "Couldn't parse remap rule: '-r __ns:=bad' (expected FROM:=TO"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, args, words):
    args = [a.format(folder=tmp_path, new=tmp_path / 'new') for a in args]
    process = subprocess.run([str(BIN / 'cover-record'), *args], env=env(), capture_output=True,
                             text=True, timeout=60, cwd=tmp_path)
    assert process.returncode == 2
    assert words in process.stderr and len(process.stderr.strip().splitlines()) == 1
    assert 'lexeme' not in process.stderr  # rcl's parser internals
    assert not any(tmp_path.iterdir())


def stop_once_said(recorder, words, timeout=30.0):
    """Wait for a stderr line holding words, then SIGINT: (exit status, stdout, stderr)."""
    watchdog = threading.Timer(timeout, recorder.kill)  # a recorder that never says it
    watchdog.start()
    try:
        err = ''
        while words not in err and recorder.poll() is None:
            err += recorder.stderr.readline()
        recorder.send_signal(signal.SIGINT)
        err += recorder.stderr.read()
        out = recorder.stdout.read()
        return recorder.wait(), out, err
    finally:
        watchdog.cancel()


def test_a_topic_given_twice_is_recorded_once(tmp_path):
    """Also when names meet only once resolved: /rosout, which the recorder publishes."""
    recorder = record(tmp_path / 'bag', 'rosout', '/rosout', 'log',
                      '--ros-args', '-r', 'log:=/rosout')
    code, out, err = stop_once_said(recorder, 'recording /rosout (')
    assert code == 0, err
    assert "/rosout is given 3 times ('rosout', '/rosout', 'log'): recorded once" in err
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    topics = info['rosbag2_bagfile_information']['topics_with_message_count']
    assert [t['topic_metadata']['name'] for t in topics] == ['/rosout']


def test_an_idle_recorder_says_what_it_waits_for_and_that_nothing_came(tmp_path):
    recorder = record(tmp_path / 'bag', 'cover/nobody_publishes', 'cover/nor_this')
    code, out, err = stop_once_said(
        recorder, 'waiting for /cover/nobody_publishes, /cover/nor_this')
    assert code == 0, err
    assert 'wrote' in out
    [warning] = [line for line in err.splitlines() if 'warning' in line]
    assert warning == ('cover-record: warning: no messages recorded: no publisher appeared '
                       'for /cover/nobody_publishes, /cover/nor_this')
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    assert info['rosbag2_bagfile_information']['message_count'] == 0  # a valid, empty bag


SHARE = Path(sys.prefix) / 'share'
SEPARATOR = '\n' + '=' * 80 + '\n'
DEPENDENCIES = {'sensor_msgs/msg/JointState': ['std_msgs/Header', 'builtin_interfaces/Time'],
                'geometry_msgs/msg/Vector3Stamped': ['std_msgs/Header', 'builtin_interfaces/Time',
                                                     'geometry_msgs/Vector3']}
QOS_V5 = ('- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n'
          '    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n'
          '    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n'
          '    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false')


def msgdef(msgtype):
    """The concatenated .msg text as rosbag2 puts it in an MCAP schema."""
    def text(name):
        package, *_, short = name.split('/')
        return (SHARE / package / 'msg' / f'{short}.msg').read_text()
    parts = [text(msgtype)] + [f'MSG: {d}\n' + text(d) for d in DEPENDENCIES[msgtype]]
    return SEPARATOR.join(parts)


def ros2_bag(folder, t, theta, q, with_tip=True):
    """A folder as `ros2 bag record -s mcap` (Humble, metadata version 5) leaves it, written
    with mcap's own ROS 2 writer."""
    from mcap_ros2.writer import Writer
    folder.mkdir()
    name = 'rosbag2_2026_12_14-10_00_00_0.mcap'
    stamps = [EPOCH_NS + round(s * 1e9) for s in t]
    topics = [('/joint_states', 'sensor_msgs/msg/JointState')]
    if with_tip:
        topics.append(('/cover/tip_deflection', 'geometry_msgs/msg/Vector3Stamped'))
    with open(folder / name, 'wb') as f:
        writer = Writer(f)
        schemas = {ty: writer.register_msgdef(ty, msgdef(ty)) for _, ty in topics}
        for topic, ty in topics:  # rosbag2 repeats each topic's QoS in its channel's metadata
            writer._channel_ids[topic] = writer._writer.register_channel(
                topic, 'cdr', schemas[ty].id, {'offered_qos_profiles': QOS_V5})
        for k, ns in enumerate(stamps):
            header = {'stamp': {'sec': ns // 10**9, 'nanosec': ns % 10**9}, 'frame_id': ''}
            writer.write_message('/joint_states', schemas['sensor_msgs/msg/JointState'],
                                 {'header': header, 'name': ['cover_joint'],
                                  'position': [float(theta[k])], 'velocity': [], 'effort': []},
                                 log_time=ns, publish_time=ns)
            if with_tip:
                writer.write_message('/cover/tip_deflection',
                                     schemas['geometry_msgs/msg/Vector3Stamped'],
                                     {'header': {**header, 'frame_id': 'cover_joint_tip'},
                                      'vector': {'x': 0.0, 'y': 0.0, 'z': float(q[k])}},
                                     log_time=ns, publish_time=ns)
        writer.finish()
    span = {'duration': {'nanoseconds': stamps[-1] - stamps[0]},
            'starting_time': {'nanoseconds_since_epoch': stamps[0]}}
    info = {'version': 5, 'storage_identifier': 'mcap', **span,
            'message_count': len(stamps) * len(topics),
            'topics_with_message_count': [
                {'topic_metadata': {'name': n, 'type': ty, 'serialization_format': 'cdr',
                                    'offered_qos_profiles': QOS_V5},
                 'message_count': len(stamps)} for n, ty in topics],
            'compression_format': '', 'compression_mode': '', 'relative_file_paths': [name],
            'files': [{'path': name, **span, 'message_count': len(stamps) * len(topics)}]}
    (folder / 'metadata.yaml').write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}))
    return folder


def identify_bag(folder, *args):
    return subprocess.run([str(BIN / 'cover-identify'), str(folder), *args],
                          capture_output=True, text=True, timeout=120)


def test_a_ros2_bag_record_folder_is_identified(tmp_path):
    seed = secrets.randbits(32)
    rng = np.random.default_rng(seed)
    mode = draw_mode(rng)
    folder = ros2_bag(tmp_path / 'ros2bag', *move(*mode, rng, POSITION_NOISE, DEFLECTION_NOISE))
    process = identify_bag(folder, '--json')
    assert process.returncode == 0, process.stderr
    found = json.loads(process.stdout)
    assert_within_bounds(json_mode(found), mode, f'seed {seed}, mode {mode}, found {found}')


def test_a_vibration_free_move_is_said_to_be_fitted_on_the_whole_record(tmp_path):
    t, theta, q = move(30.0, 0.02, 0.3, np.random.default_rng(8), POSITION_NOISE,
                       DEFLECTION_NOISE, aware=True)
    folder = ros2_bag(tmp_path / 'quiet', t, theta, q)
    table = identify_bag(folder)
    assert table.returncode == 0, table.stderr
    assert 'from the whole record' in table.stdout and 'without a mode' in table.stdout
    assert json.loads(identify_bag(folder, '--json').stdout)['mode_fit'] == 'whole_record'
    ringing = ros2_bag(tmp_path / 'ringing', *move(30.0, 0.02, 0.3, np.random.default_rng(8),
                                                   POSITION_NOISE, DEFLECTION_NOISE))
    assert 'whole record' not in identify_bag(ringing).stdout


@pytest.mark.parametrize('case, words', [
    ('no tip', 'no tip deflection'),
    ('no motion', 'no motion'),
    ('short', 'too short a record after the move'),
    ('not a bag', 'cannot read the bag'),
])
def test_unusable_bags_exit_2_with_one_line_saying_what_is_missing(tmp_path, case, words):
    t, theta, q = move(30.0, 0.02, 0.3, np.random.default_rng(8))
    if case == 'no motion':
        theta = np.zeros_like(theta)
    if case == 'short':
        t, theta, q = t[:300], theta[:300], q[:300]
    folder = tmp_path / 'nothing'
    if case != 'not a bag':
        folder = ros2_bag(tmp_path / 'bag', t, theta, q, with_tip=case != 'no tip')
    process = identify_bag(folder)
    assert process.returncode == 2
    assert words in process.stderr and len(process.stderr.strip().splitlines()) == 1
