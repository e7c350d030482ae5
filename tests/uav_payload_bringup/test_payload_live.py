"""The payload learnt in flight, live: a payload mass step set on the running sim (a parameter, as
`ros2 param set /sim_node payload_mass_step_kg 0.39` does), the estimator's payload_estimate topic
following it, recorded and analysed from the bag."""

from rcl_interfaces.srv import SetParameters

from uav_payload_analysis.analysis import analyse_bag

from .test_robustness import set_parameter
from .test_suite import check_lockstep_bag, current_stamp, sim_time_reaches, wait_for_commands

LEARNING_NOISE = [1e-6, 1e-4] * 4  # the rates' process noise with the payload learnt (docs/estimation.md)


def test_lockstep_a_mass_step_set_on_the_running_sim_is_learnt_within_5_percent(ros_node, start_suite):
    extra = {'estimator_node': {'payload_estimation': True, 'process_noise_diag': LEARNING_NOISE},
             'controller_node': {'integral_action': True}}
    suite = start_suite(lockstep=True, name='payload', extra=extra)
    wait_for_commands(ros_node)
    sim = ros_node.create_client(SetParameters, 'sim_node/set_parameters')
    assert sim.wait_for_service(timeout_sec=10.0)
    assert set_parameter(ros_node, sim, 'payload_mass_step_time_s', 0.0).successful
    assert set_parameter(ros_node, sim, 'payload_mass_step_kg', 0.39).successful  # +30 %, from the next step
    t_set = current_stamp(ros_node)
    assert sim_time_reaches(ros_node, t_set + 8.0, 240.0), 'lockstep simulation stalled'
    topics = check_lockstep_bag(suite)
    series = topics['payload_estimate']
    after = series.stamp_s > t_set + 5.0
    assert after.sum() > 200 and abs(series.mass_kg[after] / 0.39 - 1.0).max() < 0.05
    payload = analyse_bag(suite.bag_path)['payload']
    # the analysis takes the true mass from the parameter set at run time
    assert payload['true_mass_kg'] == 0.39 and abs(payload['mass_error_share']) < 0.05
    assert payload['payload_mass_observed'] and not payload['cable_length_observed']
