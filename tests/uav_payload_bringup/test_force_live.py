"""Force compensation, live: the estimator's wind states publish the force on the UAV beyond its model
(uav_payload/force_estimate), the controller's reference takes it, and the vehicle holds its setpoint in
a side wind without integral action (tests/uav_payload_control/test_force_compensation.py offline)."""

import numpy as np

from .test_suite import fly_lockstep_move

WIND_N = 0.6


def test_lockstep_the_compensating_law_holds_its_setpoint_in_a_side_wind(ros_node, start_suite):
    extra = {'sim_node': {'wind_force_n': [WIND_N, 0.0]},
             'estimator_node': {'wind_force_noise_n2_s': 0.01},
             'controller_node': {'force_compensation': True}}
    suite, topics, t_set = fly_lockstep_move(ros_node, start_suite, 'force', extra, 1.0, 1.0, 9.0)
    force = topics['force_estimate']
    late = force.stamp_s > t_set + 6.0
    assert late.sum() > 200 and set(force.frame_id) == {'world'}
    np.testing.assert_allclose(force.wrench[late, :2].mean(axis=0), [WIND_N, 0.0], atol=0.05)
    state = topics['state']
    final = state.position[state.stamp_s > t_set + 8.0]
    # uncompensated and without integral action the wind holds it about 18 cm off (offline)
    assert np.abs(final[:, 0] - 1.0).max() < 0.02 and np.abs(final[:, 1] - 1.0).max() < 0.02
    controller = [d for d in topics['diagnostics'] if d.name.endswith('controller_node')]
    assert controller[-1].level == 0 and abs(float(controller[-1].values['compensated_force_y_n']) - WIND_N) < 0.05
