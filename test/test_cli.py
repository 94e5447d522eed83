"""cover-plan as people and scripts use it: table, JSON contract, CSV, plot, exit codes."""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cover_planner.cli import main

KEYS = ('method start_rad angle_rad duration_s t1_s theta1_rad t2_s theta2_rad '
        'cruise_velocity_rad_s peak_velocity_rad_s peak_acceleration_rad_s2 peak_jerk_rad_s3 '
        'peak_voltage_v peak_torque_nm binding_limit compute_time_s').split()


def run_json(capsys, *args):
    assert main([*args, '--json']) == 0
    return json.loads(capsys.readouterr().out)


def test_json_has_the_contract_keys_in_si_units(capsys):
    data = run_json(capsys, '--angle-deg', '120', '--duration', '0.2')
    assert set(KEYS) <= set(data)
    assert data['angle_rad'] == pytest.approx(math.radians(120))
    assert math.degrees(data['peak_acceleration_rad_s2']) == pytest.approx(17280.0, rel=1e-12)
    assert data['t1_s'] == data['t2_s'] == 0.1
    assert data['binding_limit'] is None
    assert data['method'] == 'optimal'


def test_theta_values_are_absolute_and_the_angle_signed(capsys):
    data = run_json(capsys, '--start-deg', '120', '--angle-deg', '-120', '--method', 'paper-b',
                    '--b', '0.302')
    assert data['start_rad'] == pytest.approx(math.radians(120))
    assert data['angle_rad'] == pytest.approx(math.radians(-120))
    assert data['theta1_rad'] < data['start_rad'] and data['theta2_rad'] > 0.0
    assert data['method'] == 'paper_b'
    assert math.degrees(data['peak_acceleration_rad_s2']) == pytest.approx(21347.65, abs=0.01)


def test_min_time_names_the_binding_limit(capsys):
    data = run_json(capsys, '--angle-deg', '120', '--min-time')
    assert data['binding_limit'] == 'torque'
    assert data['duration_s'] < 0.2
    assert data['peak_torque_nm'] <= 1.27


def test_table_is_in_degrees(capsys):
    assert main(['--angle-deg', '120']) == 0
    out = capsys.readouterr().out
    assert 'peak acceleration    17,280.0 deg/s^2' in out
    assert 'cruise velocity      1,100.00 deg/s' in out


def test_csv_time_series(tmp_path, capsys):
    path = tmp_path / 'plan.csv'
    assert main(['--angle-deg', '120', '--csv', str(path)]) == 0
    header = path.read_text().splitlines()[0].split(',')
    assert header == ['t_s', 'position_rad', 'velocity_rad_s', 'acceleration_rad_s2',
                      'jerk_rad_s3', 'voltage_v', 'torque_nm']
    data = np.loadtxt(path, delimiter=',', skiprows=1)
    assert data[0, 0] == 0.0 and data[-1, 0] == pytest.approx(0.2)
    assert data[-1, 1] == pytest.approx(math.radians(120), rel=1e-12)
    assert np.abs(data[:, 3]).max() == pytest.approx(math.radians(17280), rel=1e-6)


def test_negative_numbers_in_any_float_notation_are_values(capsys):
    """argparse alone takes '-1e2' for an option ("expected one argument")."""
    assert run_json(capsys, '--angle-deg', '-1.2e2', '--start-deg', '-.5')['angle_rad'] == \
        pytest.approx(math.radians(-120.0), rel=1e-15)


@pytest.mark.parametrize('duration', ['0.2', '1e-9'])
def test_plot_writes_a_png(tmp_path, capsys, duration):
    """In 1 ns the paper's profiles drawn beside the plan do not exist (their t1 rounds to
    none): the plot leaves them out, where it raised."""
    path = tmp_path / 'fig.png'
    assert main(['--angle-deg', '120', '--duration', duration, '--plot', str(path)]) == 0
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.ros
@pytest.mark.parametrize('args, named', [
    (['--angle-deg', '0'], '--angle-deg 0'),
    (['--angle-deg', '120', '--duration', '0'], '0.0'),
    (['--angle-deg', '120', '--duration', '-1'], '-1.0'),
    (['--angle-deg', '120', '--duration', 'inf'], "'inf'"),
    (['--angle-deg', 'nan'], "'nan'"),
    (['--angle-deg', '120', '--method', 'fastest'], "'fastest'"),
    (['--angle-deg', '120', '--b', '0.3'], '--b 0.3'),
    (['--angle-deg', '120', '--method', 'paper-b', '--b', '0.9'], '0.9'),
    (['--angle-deg', '120', '--min-time', '--duration', '0.2'], '0.2'),
    (['--angle-deg', '120', '--min-time', '--method', 'search'], 'search'),
    (['--angle-deg', '120', '--max-torque', '1.0'], 'torque'),
    (['--angle-deg', '120', '--max-velocity', '-2'], '-2.0'),
    (['--angle-deg', '120', '--max-jerk', 'lots'], "'lots'"),
    (['--angle-deg', '120', '--csv', '/no/such/dir/x.csv'], '/no/such/dir/x.csv'),
    ([], '--angle-deg'),
    # absurd but finite numbers: refused by name, never a traceback
    (['--angle-deg', '1e306'], '1.74533e+304 rad'),
    (['--angle-deg', '1e300', '--duration', '1e-9'], '1e-09 s'),
    (['--angle-deg', '120', '--duration', '1e300'], '1e+300'),
    (['--angle-deg', '5e-324'], '5e-324'),
    (['--angle-deg', '120', '--start-deg', '1e17'], '--start-deg 1e+17'),
    # the paper's t1 = b t3 rounds to no nanosecond (it was "need 0 < t1 <= t2 < t3")
    (['--angle-deg', '120', '--method', 'search', '--duration', '1e-9'],
     'duration 1e-09 s is too short for method search at b = 0.21'),
    (['--angle-deg', '120', '--method', 'paper-b', '--b', '1e-10'], 'the shortest is 5.0'),
    # outputs: checked before planning where they can be, and named
    (['--angle-deg', '120', '--duration', '1e6', '--csv', '/tmp/never.csv'], '5e+09 rows'),
    (['--angle-deg', '120', '--csv', '/dev/full'], "'/dev/full'"),
    (['--angle-deg', '120', '--csv', ''], 'empty file name'),
    (['--angle-deg', '120', '--plot', '/tmp/never.foo'], '--plot /tmp/never.foo: the name'),
    (['--angle-deg', '120', '--plot', '/tmp/never'], '--plot /tmp/never: the name'),
    (['--angle-deg', '120', '--plot', '/proc/never.png'], "cannot write '/proc/never.png'"),
    (['--angle-deg', '120', '--plot', '/tmp'], 'is a directory'),
    # the mode's options without a mode would be dropped unseen
    (['--angle-deg', '120', '--mode-damping', '-0.1'], '--mode-damping -0.1'),
    (['--angle-deg', '120', '--max-residual', '1e-3'], '--max-residual 0.001'),
])
def test_bad_input_exits_2_with_one_line_naming_the_value(args, named):
    process = subprocess.run([sys.executable, '-m', 'cover_planner.cli', *args],
                             capture_output=True, text=True, timeout=60)
    assert process.returncode == 2
    assert process.stdout == ''
    lines = process.stderr.strip().splitlines()
    assert len(lines) == 1, process.stderr
    assert named in lines[0]
    assert 'Traceback' not in process.stderr


@pytest.mark.ros
def test_console_script_is_installed():
    script = Path(sys.executable).with_name('cover-plan')
    if not script.exists():
        pytest.fail(f'cover-plan console script missing next to {sys.executable}')
    process = subprocess.run([str(script), '--angle-deg', '120', '--json'], capture_output=True,
                             text=True, timeout=60, env=os.environ)
    assert process.returncode == 0
    assert json.loads(process.stdout)['duration_s'] == 0.2
