"""The ROS-install route: colcon build, source install/setup.bash, what `ros2 run` looks up."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXECUTABLES = ('planner', 'controller', 'sim', 'cover-plan')
SOURCES = ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'cover_planner', 'cover_sim',
           'config')


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """A colcon workspace with this checkout as its only package, built once."""
    colcon = Path(sys.executable).with_name('colcon')
    if not colcon.exists():
        pytest.fail(f'colcon is not installed next to {sys.executable}: run scripts/test')
    root = tmp_path_factory.mktemp('ws')
    package = root / 'src' / 'cover_planner'
    package.mkdir(parents=True)
    for name in SOURCES:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, package / name,
                            ignore=shutil.ignore_patterns('__pycache__', '*.egg-info'))
        else:
            shutil.copy2(source, package / name)
    env = dict(os.environ, PATH=f'{colcon.parent}:{os.environ["PATH"]}')
    build = subprocess.run([str(colcon), 'build', '--base-paths', 'src'], cwd=root, env=env,
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout + build.stderr
    return root, env


def sourced(workspace, command):
    root, env = workspace
    return subprocess.run(['bash', '-c', f'source install/setup.bash && {command}'], cwd=root,
                          env=env, capture_output=True, text=True, timeout=120)


def test_colcon_installs_the_executables_where_ros2_run_looks(workspace):
    root, _ = workspace
    lib = root / 'install' / 'cover_planner' / 'lib' / 'cover_planner'
    for name in EXECUTABLES:
        assert (lib / name).is_file(), f'{name} missing in {lib}'
        assert os.access(lib / name, os.X_OK)


def test_ament_index_finds_the_package_after_sourcing(workspace):
    root, _ = workspace
    lookup = sourced(workspace, f'{sys.executable} -c "from ament_index_python.packages import '
                                'get_package_prefix, get_package_share_directory as share; '
                                "print(get_package_prefix('cover_planner')); "
                                "print(share('cover_planner'))\"")
    assert lookup.returncode == 0, lookup.stderr
    prefix, share = lookup.stdout.split()
    assert Path(prefix) == root / 'install' / 'cover_planner'
    assert (Path(share) / 'package.xml').is_file()
    assert (Path(share) / 'config' / 'cover_planner.yaml').is_file()


def test_installed_cover_plan_runs_as_ros2_run_would(workspace):
    """`ros2 run cover_planner cover-plan` executes PREFIX/lib/cover_planner/cover-plan."""
    run = sourced(workspace, f'"$({sys.executable} -c "from ament_index_python.packages import '
                             "get_package_prefix; print(get_package_prefix('cover_planner'))\")"
                             '/lib/cover_planner/cover-plan" --angle-deg 120 --json')
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)['binding_limit'] is None
