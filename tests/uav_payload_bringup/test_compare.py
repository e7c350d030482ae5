"""The comparison campaign, in its quick form: it flies, records, analyses and writes the table."""

import json

from uav_payload_bringup.compare import main


def test_quick_campaign_writes_a_table(tmp_path, capsys):
    from ..conftest import PARAMS_FILE

    assert main(['--params-file', str(PARAMS_FILE), '--out', str(tmp_path), '--quick']) == 0
    rows = json.loads((tmp_path / 'table.json').read_text())
    by_name = {r['controller']: r for r in rows}
    assert set(by_name) == {f'{c} {i}' for c in ('hinf', 'hinf+integral', 'lqr') for i in ('physical', 'virtual')}
    for row in rows:
        assert row['steady error cm (max)'] < 2.0 and row['failed solves'] == 0
    # the paper's law keeps a steady error under a constant side wind; integral action removes it
    assert by_name['hinf physical']['side wind 0.5 N: steady error cm'] > 5.0
    assert by_name['hinf+integral physical']['side wind 0.5 N: steady error cm'] < 1.0
    assert '| controller |' in (tmp_path / 'table.md').read_text()
