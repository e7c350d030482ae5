"""The analysis's reading of the plant's flight modes from the sim's diagnostics."""

import pytest

from uav_payload_analysis.analysis import flight_modes
from uav_payload_core.bagread import DiagnosticRecord


def record(log_s, mode, name='uav_payload: sim_node'):
    return DiagnosticRecord(log_s, name, 0, '', {'mode': mode})


def test_modes_are_the_changes_and_the_time_in_each_sums_to_the_span():
    diagnostics = [record(10.0, 'hold'), record(10.2, 'external'), record(11.2, 'external'),
                   record(12.0, 'hold'), record(12.0, 'hold', name='uav_payload: controller_node'),
                   record(12.3, 'handover'), record(12.8, 'external'), record(15.0, 'external')]
    modes = flight_modes(diagnostics, t0_s=10.0)
    assert [(c['mode'], c['t_s']) for c in modes['changes']] == [
        ('hold', 0.0), ('external', pytest.approx(0.2)), ('hold', pytest.approx(2.0)),
        ('handover', pytest.approx(2.3)), ('external', pytest.approx(2.8))]
    time_in = modes['time_in_mode_s']
    assert time_in['hold'] == pytest.approx(0.2 + 0.3)
    assert time_in['handover'] == pytest.approx(0.5)
    assert time_in['external'] == pytest.approx(1.8 + 2.2)
    assert sum(time_in.values()) == pytest.approx(5.0)


def test_no_sim_diagnostics_give_no_modes():
    assert flight_modes([record(1.0, 'hold', name='uav_payload: estimator_node')], None) == {
        'changes': [], 'time_in_mode_s': {}}
