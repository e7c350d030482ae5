"""The analysis command: report, figures and animation, comparison, export, and bad input."""

import json
import math

import numpy as np
import pytest
from PIL import Image

from uav_payload_analysis.cli import main
from uav_payload_core.bagread import read_suite_topics

from ..conftest import PARAMS_FILE
from .synthetic import first_order_step, write_run


@pytest.fixture
def run_bag(tmp_path):
    t, pos = first_order_step(0.5, duration=6.0)
    pos[:, 2] = 0.1 * np.sin(3 * t) * np.exp(-t)
    f = np.clip(12.0 + 40 * np.exp(-t), 3.0, 30.0)  # saturated at 30 N for the first second
    return write_run(tmp_path / 'run', t, pos, command=np.column_stack([f, np.zeros(len(t))]),
                     params_text=PARAMS_FILE.read_text())


def test_one_bag_gives_metrics_figures_animation_and_a_report(run_bag, tmp_path, capsys):
    out = tmp_path / 'out'
    assert main([str(run_bag), '--out', str(out), '--fps', '5', '--export']) == 0
    printed = capsys.readouterr().out
    assert 'report:' in printed and 'settle s' in printed
    result = json.loads((out / 'metrics.json').read_text())
    assert result['inputs'] == 'physical'
    assert result['control']['time_saturated_s'] == pytest.approx(math.log(40 / 18), abs=0.02)
    assert result['segments'][0]['settling_time_s'] == pytest.approx(0.5 * math.log(50), abs=0.01)
    assert result['estimation']['consistency']['noise_to_assumed_std']['y'] == pytest.approx(0.0)
    for name in ('states_a', 'states_b', 'inputs_a', 'payload_angle', 'estimation_error', 'loop_timing'):
        with Image.open(out / 'figures' / f'{name}.png') as img:
            assert img.size[0] >= 800 and img.size[1] >= 300
    with Image.open(out / 'figures' / 'states_a.png') as img:
        assert img.size == (800, 900)
    with Image.open(out / 'animation.gif') as gif:
        assert gif.n_frames == result['animation']['frames'] == int(6.0 * 5) + 1
    md = (out / 'report.md').read_text()
    assert '| (0, 1) |' in md and 'figures/states_a.png' in md and 'animation.gif' in md
    # these estimates were written by the test, not by the filter: the covariance replay says so
    replay = result['estimation']['nees_nis']
    assert replay['replay_mismatch_steps'] > 0.9 * replay['steps']
    assert '| NEES | 8 |' in md and '| NIS | 4 |' in md
    page = (out / 'report.html').read_text()
    assert page.count('data:image/png;base64,') == 6 and 'data:image/gif;base64,' in page
    header = (out / 'export' / 'aligned.csv').read_text().splitlines()[0].split(',')
    assert header[:2] == ['stamp_s', 'true_y'] and 'est_theta' in header and 'cmd_force_z_n' in header
    assert len((out / 'export' / 'state.csv').read_text().splitlines()) == 602


def test_two_bags_are_compared_in_one_table(tmp_path, capsys):
    bags = []
    for tau in (0.3, 0.9):
        t, pos = first_order_step(tau)
        bags.append(str(write_run(tmp_path / f'tau{tau}', t, pos)))
    out = tmp_path / 'cmp'
    assert main([*bags, '--out', str(out), '--labels', 'fast,slow', '--no-animation']) == 0
    table = json.loads((out / 'metrics.json').read_text())['comparison']
    settle = table['settling time, max over segments [s]']
    assert settle['fast'] == pytest.approx(0.3 * math.log(50), abs=0.01)
    assert settle['slow'] == pytest.approx(0.9 * math.log(50), abs=0.01)
    assert (out / 'comparison.png').exists() and (out / 'fast' / 'report.html').exists()
    assert 'fast' in capsys.readouterr().out.split('== comparison')[1]


def test_truncated_bag_is_analysed_as_far_as_it_goes(run_bag, tmp_path, capsys):
    mcap = next(run_bag.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * 0.6)])  # the end (summary, footer) is lost
    out = tmp_path / 'trunc'
    assert main([str(run_bag), '--out', str(out), '--no-animation']) == 0
    result = json.loads((out / 'metrics.json').read_text())
    assert result['truncated'] and 'truncated' in capsys.readouterr().out


def test_missing_topic_is_named_and_the_rest_analysed(tmp_path, capsys):
    t, pos = first_order_step(0.5)
    bag = write_run(tmp_path / 'nocmd', t, pos, topics=('state', 'measurement', 'state_estimate', 'setpoint'))
    assert main([str(bag), '--out', str(tmp_path / 'o'), '--no-animation']) == 0
    out = capsys.readouterr().out
    assert 'missing topics: command' in out and 'not computed: control' in out
    result = json.loads((tmp_path / 'o' / 'metrics.json').read_text())
    assert result['segments'] and 'control' not in result


@pytest.mark.parametrize('make_path, message', [
    (lambda p: p / 'nothing-here', 'does not exist'),
    (lambda p: (p / 'notabag').mkdir() or p / 'notabag', 'not a readable bag'),
    (lambda p: (p / 'file.mcap').write_bytes(b'garbage') and p / 'file.mcap', 'not a readable bag'),
])
def test_bad_paths_give_one_clear_line(tmp_path, capsys, make_path, message):
    path = make_path(tmp_path)
    assert main([str(path), '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert message in err and 'Traceback' not in err and len(err.strip().splitlines()) == 1


def test_parquet_export_reads_back_as_the_bag(run_bag, tmp_path):
    import pyarrow.parquet as pq

    assert main([str(run_bag), '--out', str(tmp_path / 'o'), '--no-animation', '--parquet']) == 0
    table = pq.read_table(tmp_path / 'o' / 'export' / 'state.parquet')
    state = read_suite_topics(run_bag)['state']
    np.testing.assert_array_equal(table.column('y_pos').to_numpy(), state.position[:, 0])
    np.testing.assert_array_equal(table.column('stamp_s').to_numpy(), state.stamp_s)
