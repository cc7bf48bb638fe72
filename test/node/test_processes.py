"""sihd_node as a separate process: 1 kHz over loopback, clean exit, colcon install."""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sihd_ros.live import EstimateRecorder, spin_until

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


@pytest.fixture()
def recorder():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = EstimateRecorder(name='test_process_recorder', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def stop(process: subprocess.Popen, sig=signal.SIGINT) -> tuple[int, str]:
    """Signal a process, wait for it, return (exit code, stderr)."""
    if process.poll() is None:
        process.send_signal(sig)
    _, err = process.communicate(timeout=20)
    return process.returncode, err


def run_live(command: list[str], bag: Path, recorder, env=None, seconds=None,
             cwd=None) -> tuple:
    """Start the node command, play ``bag`` into it, return (sent, received, node stderr)."""
    node_process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True, env=env,
                                    cwd=cwd)
    recorder_node, executor = recorder
    try:
        assert spin_until(executor, lambda: recorder_node.subscription.get_publisher_count()
                          > 0, 30.0), 'sihd_node did not come up'
        play = [str(BIN / 'sihd_play'), str(bag), '--wait-subscribers', '1']
        if seconds is not None:
            play += ['--duration', str(seconds)]
        player = subprocess.Popen(play, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True)
        assert spin_until(executor, lambda: player.poll() is not None, 120.0)
        out, err = player.communicate()
        assert player.returncode == 0, err
        sent = int(out.split('published ')[1].split()[0])
        count = -1
        while count != len(recorder_node.messages):  # until one quiet half second
            count = len(recorder_node.messages)
            spin_until(executor, lambda: False, 0.5)
    finally:
        code, err = stop(node_process, signal.SIGTERM)
    stamps = sorted(m[0] for m in recorder_node.messages)
    holes = [(i, b - a) for i, (a, b) in enumerate(zip(stamps, stamps[1:])) if b - a > 1.5e6]
    return sent, len(recorder_node.messages), code, err + f'\nholes (index, ns): {holes[:10]}'


def test_separate_processes_at_1khz_deliver_999_per_mille(recorder, bag_factory, tmp_path):
    bag = bag_factory(tmp_path / 'static12', scenario='static', seed=5)
    sent, received, code, err = run_live(
        [str(BIN / 'sihd_node'), '--ros-args', '--params-file', str(ROOT / 'config/craft.yaml')],
        bag, recorder, seconds=12.0)
    assert sent >= 12_000
    assert received >= 0.999 * sent, f'{received} of {sent}; {err}'
    assert code == 0 and 'Traceback' not in err, err


def test_sigint_exits_cleanly_and_bad_parameters_exit_non_zero():
    env = dict(os.environ)
    process = subprocess.Popen([str(BIN / 'sihd_node')], stderr=subprocess.PIPE, text=True,
                               env=env)
    try:
        process.wait(timeout=2)
    except subprocess.TimeoutExpired:
        pass
    code, err = stop(process, signal.SIGINT)
    assert code == 0 and 'Traceback' not in err, err
    bad = subprocess.run([str(BIN / 'sihd_node'), '--ros-args', '-p', 'theta_2:=1.0'],
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 1
    assert 'theta_2 = 1.0 is outside the allowed range [0.0, 1.0)' in bad.stderr


def test_colcon_build_installs_a_node_that_estimates(recorder, bag_factory, tmp_path):
    base = tmp_path / 'ws'
    build = subprocess.run(
        [str(BIN / 'colcon'), '--log-base', str(base / 'log'), 'build', '--base-paths',
         str(ROOT), '--build-base', str(base / 'build'), '--install-base',
         str(base / 'install')], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert build.returncode == 0, build.stdout + build.stderr
    prefix = base / 'install' / 'sihd_ros'
    executable = prefix / 'lib' / 'sihd_ros' / 'sihd_node'
    params = prefix / 'share' / 'sihd_ros' / 'config' / 'craft.yaml'
    assert executable.exists() and params.exists()
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    env = {**os.environ, 'PYTHONPATH': str(site), 'AMENT_PREFIX_PATH': str(prefix)}
    where = subprocess.run([sys.executable, '-c', 'import sihd_ros; print(sihd_ros.__file__)'],
                           env=env, capture_output=True, text=True, check=True, cwd=tmp_path)
    assert where.stdout.startswith(str(site)), where.stdout  # the installed copy runs
    bag = bag_factory(tmp_path / 'static2', scenario='static', seed=6)
    sent, received, code, err = run_live(
        [str(executable), '--ros-args', '--params-file', str(params)], bag, recorder, env,
        seconds=2.0, cwd=tmp_path)
    assert received >= 0.99 * sent and received > 1000, err
    assert code == 0, err


def test_parameter_services_of_the_node_process(recorder):
    """main()'s executor serves the parameter services: refusal with reason, then success."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters
    node_process = subprocess.Popen([str(BIN / 'sihd_node')], stderr=subprocess.PIPE, text=True)
    client_node, executor = recorder
    try:
        setter = client_node.create_client(SetParameters, '/sihd_node/set_parameters')
        getter = client_node.create_client(GetParameters, '/sihd_node/get_parameters')
        assert spin_until(executor, lambda: setter.service_is_ready()
                          and getter.service_is_ready(), 30.0)
        results = []
        for value in (1.0, 0.8):
            future = setter.call_async(SetParameters.Request(parameters=[Parameter(
                name='alpha', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                   double_value=value))]))
            assert spin_until(executor, future.done, 10.0)
            results.append(future.result().results[0])
        future = getter.call_async(GetParameters.Request(names=['alpha']))
        assert spin_until(executor, future.done, 10.0)
    finally:
        code, err = stop(node_process, signal.SIGTERM)
    assert not results[0].successful and 'alpha = 1.0 is outside' in results[0].reason
    assert results[1].successful
    assert future.result().values[0].double_value == 0.8
    assert code == 0 and 'Traceback' not in err, err
