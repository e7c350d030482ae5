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


def test_the_loops_failures_count_while_the_plant_stepped_and_the_report_states_them_first(tmp_path):
    """Failsafe entries and filter restarts from each node's last diagnostics up to the last state: the
    controller's failsafe when the sim is stopped first (after the last state) is not the run's."""
    from uav_payload_analysis.analysis import loop_failure_windows, loop_failures
    from uav_payload_analysis.report import Report, add_run_sections
    import numpy as np

    from uav_payload_core.bagread import DiagnosticRecord, JointSeries

    def record(t, node, **values):
        return DiagnosticRecord(t, f'uav_payload: {node}', 0, '', {k: str(v) for k, v in values.items()})

    state = JointSeries(np.arange(3) * 0.01, np.array([10.0, 10.01, 10.02]), np.zeros((3, 4)), np.zeros((3, 4)))
    diag = [record(9.0, 'sim_node', failsafe_entries=0), record(9.5, 'estimator_node', filter_restarts=0),
            record(10.01, 'sim_node', failsafe_entries=1), record(9.9, 'controller_node', failsafe_entries=0),
            record(10.5, 'controller_node', failsafe_entries=1), record(10.6, 'estimator_node', filter_restarts=1)]
    failures = loop_failures(diag, state)
    assert failures == {'plant_failsafe_entries': 1, 'controller_failsafe_entries': 0, 'filter_restarts': 0}
    assert loop_failures([], None) == {'plant_failsafe_entries': 0, 'controller_failsafe_entries': 0,
                                       'filter_restarts': 0}
    assert loop_failure_windows(diag, state) == [('plant_failsafe_entries', 9.0, 10.01)]
    two = diag + [record(10.02, 'sim_node', failsafe_entries=3)]
    assert loop_failure_windows(two, state) == [('plant_failsafe_entries', 9.0, 10.01)] + \
        [('plant_failsafe_entries', 10.01, 10.02)] * 2
    assert loop_failure_windows([], None) == []
    report = Report('run')
    add_run_sections(report, {'loop': {'failures': failures}})
    first = report.markdown(tmp_path).split('\n')[2]
    assert first == ('**The loop failed.** Failsafe entries: 1 (vehicle 1, controller 0); filter restarts: 0.')
    timed = Report('run')
    windows = [{'failure': 'plant_failsafe_entries', 'after_t_s': 0.0, 'by_t_s': 0.01}]
    add_run_sections(timed, {'loop': {'failures': failures, 'failure_windows': windows}})
    assert timed.markdown(tmp_path).split('\n')[2].endswith('When (diagnostics at 1 Hz): plant failsafe by t = 0.0 s.')
    clean = Report('run')
    add_run_sections(clean, {'loop': {'failures': dict.fromkeys(failures, 0)}})
    assert clean.markdown(tmp_path).split('\n')[2].startswith('Failsafe entries: 0 (vehicle 0, controller 0)')
