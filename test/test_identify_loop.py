"""Record a move of the sim, identify the mode, plan for it, and measure the
residual in closed loop (simulated time). The sim's cover gets a mode drawn at random over
10-80 Hz, zeta 0.005-0.1, L 0.1-0.5 m and noisy position feedback, which the controller
sees too."""
import json
import secrets
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cover_sim.closed_loop import RESIDUAL_WINDOW, ClosedLoop
from cover_sim.demo import record
from cover_sim.synthetic_move import POSITION_NOISE, draw_mode
from test_identify import assert_within_bounds, json_mode

DOMAIN = 137
BIN = Path(sys.executable).parent


def mode_params(frequency, damping, lever):
    return {'mode_frequency': frequency, 'mode_damping': damping, 'mode_lever': lever}


def open_once(planner, sim, folder=None):
    loop = ClosedLoop(domain_id=DOMAIN, planner=planner, sim=sim)
    bag = None
    try:
        if folder is not None:
            bag = record(loop, folder)
        report = loop.move('open', settle=RESIDUAL_WINDOW + 0.1)
    finally:
        loop.close()
        if bag is not None:
            bag.close()
    assert report.status is not None, report.response.message
    assert report.status['state'] == 'succeeded', report.status
    return report


@pytest.fixture(scope='module')
def identified(tmp_path_factory):
    seed = secrets.randbits(31)
    truth = draw_mode(np.random.default_rng(seed))
    sim = {**mode_params(*truth), 'position_noise': POSITION_NOISE, 'noise_seed': seed,
           'step_timeout': 5.0}
    folder = tmp_path_factory.mktemp('loop') / 'rigid_open'
    open_once({}, sim, folder)
    process = subprocess.run([str(BIN / 'cover-identify'), str(folder), '--json'],
                             capture_output=True, text=True, timeout=300)
    assert process.returncode == 0, process.stderr
    return dict(seed=seed, truth=truth, sim=sim, found=json.loads(process.stdout))


def test_the_sims_mode_is_identified_from_its_recording(identified):
    found = identified['found']
    detail = f"seed {identified['seed']}, mode {identified['truth']}, found {found}"
    print(detail)
    assert_within_bounds(json_mode(found), identified['truth'], detail)


def test_planning_for_the_identified_mode_leaves_at_most_5_um(identified):
    found = identified['found']
    # as fast as the limits and the bound allow: a low mode cannot be met in the default 0.2 s
    planner = {**mode_params(found['mode_frequency_hz'], found['mode_damping'],
                             found['mode_lever_m']), 'min_time': True}
    # the plan is judged on the true cover without sensor noise: fed back through the PID,
    # 1e-5 rad of position noise alone excites a light, long cover by several um (README)
    report = open_once(planner, {**identified['sim'], 'position_noise': 0.0})
    print(f"seed {identified['seed']}, mode {identified['truth']}: measured residual "
          f'{report.residual_vibration * 1e6:.3f} um')
    assert report.residual_vibration <= 5e-6
