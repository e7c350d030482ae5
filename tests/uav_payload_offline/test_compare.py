"""The comparison campaign, in its quick form: it flies, records, analyses and writes the table."""

import json

from uav_payload_offline.compare import main
from uav_payload_core.bag import PARAMS_FILE_NAME
from uav_payload_core.config import load_suite_parameters


def test_quick_campaign_writes_a_table_into_a_used_folder_and_bad_input_is_one_line(tmp_path, capsys):
    from ..conftest import PARAMS_FILE

    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**: [unclosed\n')
    assert main(['--params-file', str(bad), '--out', str(tmp_path / 'x'), '--quick']) == 2
    err = capsys.readouterr().err
    assert err.startswith('error:') and 'not valid YAML' in err and 'Traceback' not in err
    # a folder of an earlier campaign: its runs are flown again, nothing of the old ones is left
    stale = tmp_path / 'hinf_physical' / 'scenario1'
    stale.mkdir(parents=True)
    (stale / 'leftover.txt').write_text('from an earlier run')
    assert main(['--params-file', str(PARAMS_FILE), '--out', str(tmp_path), '--quick']) == 0
    assert not (stale / 'leftover.txt').exists() and (stale / 'metadata.yaml').exists()
    rows = json.loads((tmp_path / 'table.json').read_text())
    by_name = {r['controller']: r for r in rows}
    assert set(by_name) == {f'{c} {i}' for c in ('hinf', 'hinf+integral', 'hinf adaptive', 'lqr')
                            for i in ('physical', 'virtual')}
    for row in rows:
        assert row['steady error cm (max)'] < 2.0 and row['failed solves'] == 0
    # the paper's law keeps a steady error under a constant side wind; integral action removes it
    assert by_name['hinf physical']['side wind 0.5 N: steady error cm'] > 5.0
    assert by_name['hinf+integral physical']['side wind 0.5 N: steady error cm'] < 1.0
    assert '| controller |' in (tmp_path / 'table.md').read_text()
    # each bag keeps the convention it was flown in
    kept = load_suite_parameters(tmp_path / 'hinf_virtual' / 'scenario1' / PARAMS_FILE_NAME)
    assert kept.sim['inputs'] == kept.controller['inputs'] == 'virtual'
    # the compare bags decode with the strict ROS 2 decoder and with rosbags
    from ..conftest import decode_every_channel

    assert decode_every_channel(tmp_path / 'hinf_virtual' / 'scenario1')['/uav_payload/state'] > 100
