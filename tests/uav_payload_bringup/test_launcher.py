"""The project launcher as a user runs it: Ctrl-C stops every node cleanly and closes the bag;
a node that dies makes it exit non-zero."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uav_payload_core.bagread import read_suite_topics

from ..conftest import LEFTOVER_VARIABLE, PARAMS_FILE, decode_every_channel, leftovers


def start_launcher(tmp_path, *args, tag=None):
    env = dict(os.environ) if tag is None else {**os.environ, LEFTOVER_VARIABLE: tag}
    return subprocess.Popen([sys.executable, '-m', 'uav_payload_bringup.launcher', '--params-file', str(PARAMS_FILE),
                             '--bag-directory', str(tmp_path), '--bag-name', 'run', '--log-dir', str(tmp_path / 'logs'),
                             *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def wait_for_states(proc, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if ' states' in line and not line.rstrip().endswith(' 0 states'):
            return True
        if proc.poll() is not None:
            return False
    return False


def children(pid):
    out = subprocess.run(['pgrep', '-P', str(pid), '-a'], capture_output=True, text=True).stdout
    return {line.split()[2].rsplit('/', 1)[-1]: int(line.split()[0]) for line in out.splitlines() if line.strip()}


def test_ctrl_c_stops_every_node_and_closes_the_bag(ros_domain, tmp_path):
    proc = start_launcher(tmp_path)
    assert wait_for_states(proc), proc.stderr.read()
    nodes = children(proc.pid)
    assert {'sim_node', 'estimator_node', 'controller_node', 'recorder_node'} <= set(nodes)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert f'bag: {tmp_path / "run"}' in out
    for pid in nodes.values():
        assert not os.path.exists(f'/proc/{pid}') or open(f'/proc/{pid}/stat').read().split()[2] == 'Z'
    assert (tmp_path / 'run' / 'metadata.yaml').exists()
    topics = read_suite_topics(tmp_path / 'run')
    assert not topics['truncated'] and len(topics['command'].stamp_s) > 50
    # the mcap library reads it too, with its summary and the rosbag2 metadata record
    from mcap.reader import make_reader

    with next((tmp_path / 'run').glob('*.mcap')).open('rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        counts = summary.statistics.channel_message_counts
        by_topic = {ch.topic: counts.get(cid, 0) for cid, ch in summary.channels.items()}
        assert by_topic['/uav_payload/command'] == len(topics['command'].stamp_s)
        assert {'/uav_payload/state', '/diagnostics', '/clock'} <= set(by_topic)
        assert any(m.name == 'rosbag2' for m in reader.iter_metadata())
    # every channel, /diagnostics and /parameter_events included, decodes with the strict ROS 2 decoder
    decoded = decode_every_channel(tmp_path / 'run')
    assert all(decoded.get(topic) == n for topic, n in by_topic.items() if n), (decoded, by_topic)


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_the_launcher_stopped_by_a_signal_leaves_no_process_behind(ros_domain, tmp_path, signum):
    """Ctrl-C or SIGTERM (a service manager, `kill`): every node ends, and so does every process they
    started (the controller's fitting process), within the launcher's stop."""
    tag = f'launcher-{signum}-{time.time_ns()}'
    proc = start_launcher(tmp_path, tag=tag)
    assert wait_for_states(proc), proc.stderr.read()
    running = leftovers(tag, 0.0)
    assert any('controller_node' in c for c in running.values())
    assert any('multiprocessing' in c for c in running.values())  # the fitting process is there to end
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert leftovers(tag) == {}


def test_a_dying_node_makes_the_launcher_fail(ros_domain, tmp_path):
    proc = start_launcher(tmp_path, '--no-record')
    assert wait_for_states(proc), proc.stderr.read()
    os.kill(children(proc.pid)['controller_node'], signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert 'died' in err and 'controller_node' in err


def test_launcher_overrides_quote_strings_that_rcl_would_read_as_booleans():
    import yaml

    from uav_payload_bringup.launcher import _QuotingDumper

    text = yaml.dump({'/**/recorder_node': {'ros__parameters': {'bag_name': 'n', 'use_sim_time': True}}},
                     Dumper=_QuotingDumper)
    assert "'bag_name': 'n'" in text and "'use_sim_time': true" in text


def test_sigusr1_makes_a_node_dump_its_stacks_and_carry_on(ros_domain, tmp_path):
    from uav_payload_bringup.launcher import executable_path

    log = tmp_path / 'controller.log'
    with log.open('w') as out:
        proc = subprocess.Popen([str(executable_path('uav_payload_control', 'controller_node')), '--ros-args',
                                 '--params-file', str(PARAMS_FILE)], stdout=out, stderr=subprocess.STDOUT)
        try:
            end = time.monotonic() + 30.0
            while 'H-infinity controller' not in log.read_text() and time.monotonic() < end:
                time.sleep(0.1)
            proc.send_signal(signal.SIGUSR1)
            time.sleep(1.0)
            assert proc.poll() is None  # still running
            text = log.read_text()
            assert 'most recent call first' in text and 'in run_nodes' in text
        finally:
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=20) == 0


def test_an_unsourced_shell_runs_the_venvs_nodes_and_a_missing_one_is_one_clear_line(monkeypatch):
    from uav_payload_bringup.launcher import LaunchError, executable_path

    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    # the project's packages are installed into the venv too: their entry points stand beside its Python
    assert executable_path('uav_payload_sim', 'sim_node') == Path(sys.executable).parent / 'sim_node'
    with pytest.raises(LaunchError, match='source ros2_ws/install/setup.bash'):
        executable_path('uav_payload_sim', 'no_such_node')


def test_the_demo_fails_when_the_loop_failed_safe_or_a_setpoint_was_not_acted_on_or_reached(capsys):
    from uav_payload_bringup.demo import _loop_held

    schedule = [(0.0, 1.0), (1.0, 1.0), (1.0, 2.0)]
    ok = dict.fromkeys(('plant_failsafe_entries', 'controller_failsafe_entries', 'filter_restarts'), 0)

    def result(failures, segments):
        return {'loop': {'failures': failures},
                'segments': [{'setpoint_y_m': y, 'setpoint_z_m': z, 'final_error_m': e} for y, z, e in segments]}

    flown = [(0.0, 1.0, 0.001), (1.0, 1.0, 0.01), (1.0, 2.0, 0.004)]
    assert _loop_held(result(ok, flown), schedule, cut_short=False)
    assert not _loop_held(result({**ok, 'plant_failsafe_entries': 1}, flown), schedule, cut_short=False)
    assert not _loop_held(result({**ok, 'filter_restarts': 2}, flown), schedule, cut_short=False)
    assert not _loop_held(result(ok, flown[:2]), schedule, cut_short=False)  # the last one never acted on
    assert not _loop_held(result(ok, [flown[0], (1.0, 1.0, 0.3), flown[2]]), schedule, cut_short=False)
    # cut short: the last segment flown need not have arrived, and the rest of the schedule was not sent
    assert _loop_held(result(ok, [flown[0], (1.0, 1.0, 0.3)]), schedule, cut_short=True)
    assert 'error: the loop did not hold' in capsys.readouterr().err
    # a failsafe entry within a stall of the machine itself is the machine's, one outside it the suite's
    from uav_payload_ros.stalls import Stalls

    entry = {**result({**ok, 'plant_failsafe_entries': 1}, flown)}
    entry['loop']['failure_windows'] = [{'failure': 'plant_failsafe_entries', 'after_log_s': 100.0, 'by_log_s': 101.0}]
    stalled = Stalls(late=[(99.8, 80.0)], realtime=True, start_s=90.0, end_s=110.0)
    assert _loop_held(entry, schedule, cut_short=False, stalls=stalled)
    assert '1 in a stall of the machine itself' in capsys.readouterr().out
    elsewhere = Stalls(late=[(105.0, 80.0)], realtime=True, start_s=90.0, end_s=110.0)
    assert not _loop_held(entry, schedule, cut_short=False, stalls=elsewhere)
