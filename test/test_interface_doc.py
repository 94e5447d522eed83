"""doc/interface.md names everything other programs may rely on: each topic and service,
each reason and plan code, each CLI flag and each JSON key the code has."""
import inspect
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from cover_planner import identify, identify_motor
from cover_planner.codes import Reason
from cover_planner.plan import PlanStatus
from cover_planner.ros import diagnostics, messages

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / 'doc' / 'interface.md').read_text()
#: the executables whose flags the page lists, as console scripts of this virtualenv
CLIS = ('cover-plan', 'cover-identify', 'cover-record', 'cover-demo')


def named(text: str) -> bool:
    return named_in(text, DOC)


def named_in(text: str, part: str) -> bool:
    return f'`{text}`' in part or re.search(rf'[`\s(,[|]{re.escape(text)}[`\s),;.\]|]', part)


def keys_of(part: str) -> set[str]:
    """The keys a part of the page names as keys: in backticks, or in a code block's list."""
    blocks = re.findall(r'```\n(.*?)```', part, re.S)
    return set(re.findall(r'`([a-z][a-z0-9_]*)`', part)) | \
        {key for block in blocks for key in re.split(r'[\s,]+', block) if key}


def test_no_placeholder_is_left():
    assert '@@' not in DOC


@pytest.mark.parametrize('name', [value for key, value in vars(messages).items()
                                  if key.endswith(('_TOPIC', '_SERVICE'))] + [diagnostics.TOPIC])
def test_each_topic_and_service_is_named(name):
    assert named(name), name


@pytest.mark.parametrize('code', [code.value for code in Reason if code.value]
                         + [status.value for status in PlanStatus])
def test_each_code_is_named(code):
    assert named(code), code


def flags(executable: str) -> set[str]:
    script = Path(sys.executable).with_name(executable)
    shown = subprocess.run([str(script), '--help'], capture_output=True, text=True,
                           check=True, timeout=60).stdout
    return set(re.findall(r'(?<![\w-])(--[a-z][a-z0-9-]*)', shown)) - {'--help', '--ros-args'}


@pytest.mark.ros
@pytest.mark.parametrize('executable', CLIS)
def test_each_cli_flag_is_named(executable):
    missing = sorted(flag for flag in flags(executable) if not named(flag))
    assert not missing, f'{executable}: {missing}'


def json_keys(function) -> list[str]:
    """The literal keys of the dict an as_json() returns."""
    return re.findall(r"'([a-z][a-z0-9_]*)':", inspect.getsource(function))


@pytest.mark.parametrize('key', json_keys(identify.Identification.as_json)
                         + json_keys(identify_motor.MotorIdentification.as_json))
def test_each_identify_json_key_is_named(key):
    assert named(key), key


def section(heading: str) -> str:
    """The page's text under a '## ' heading, to the next one."""
    start = DOC.index(f'\n## {heading}\n')
    end = DOC.find('\n## ', start + 1)
    return DOC[start:end if end >= 0 else None]


@pytest.mark.ros
def test_each_cover_plan_json_key_is_named_in_its_section():
    script = Path(sys.executable).with_name('cover-plan')
    shown = subprocess.run([str(script), '--angle-deg', '120', '--mode-frequency', '30',
                            '--json'], capture_output=True, text=True, check=True,
                           timeout=120).stdout
    missing = sorted(set(json.loads(shown)) - keys_of(section('`cover-plan`')))
    assert not missing, missing


def test_each_motion_status_key_is_named_in_the_topics_row():
    from cover_planner.control import ControlLaw
    row = next(line for line in DOC.splitlines() if line.startswith('| `cover/motion_status`'))
    missing = sorted(set(ControlLaw().status_values()) - keys_of(row))
    assert not missing, missing
