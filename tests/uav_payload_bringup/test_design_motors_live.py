"""The motors in the design model, live: the filter estimates the motors' outputs and publishes them with
the estimate (its effort), the controller's law acts on them, and the vehicle on 72 ms motors settles
where the paper's law limit-cycles (tests/uav_payload_control/test_design_motors.py offline)."""

import numpy as np

from uav_payload_core.bagread import iter_messages
from uav_payload_core.cdr import read_joint_effort

from .test_suite import fly_lockstep_move

MOTORS_S = 0.072


def test_lockstep_the_law_designed_for_72_ms_motors_flies_on_the_filters_motor_estimates(ros_node, start_suite):
    extra = {'sim_node': {'lift_time_constant_s': MOTORS_S, 'torque_time_constant_s': MOTORS_S},
             'estimator_node': {'filter_lift_time_constant_s': MOTORS_S, 'filter_torque_time_constant_s': MOTORS_S},
             'controller_node': {'design_lift_time_constant_s': MOTORS_S, 'design_torque_time_constant_s': MOTORS_S}}
    suite, topics, t_set = fly_lockstep_move(ros_node, start_suite, 'motors', extra, 1.0, 1.0, 9.0)
    _, messages = iter_messages(suite.bag_path)
    efforts = [read_joint_effort(m.data) for m in messages if m.topic == '/uav_payload/state_estimate']
    # every estimate carries the motors' outputs: near hover, (0, (M + m) g, 0, 0) as generalised forces
    assert len(efforts) > 500 and all(len(e) == 4 for e in efforts)
    last = np.array(efforts[-50:])
    assert np.abs(last[:, 1] - 1.3 * 9.81).max() < 0.3 and np.abs(last[:, [0, 2, 3]]).max() < 0.3
    state = topics['state']
    final = state.position[state.stamp_s > t_set + 8.0]
    assert np.abs(final[:, 0] - 1.0).max() < 0.02 and np.abs(final[:, 1] - 1.0).max() < 0.02
    assert np.abs(final[:, 2]).max() < 0.02  # no limit cycle of the swing
    controller = [d for d in topics['diagnostics'] if d.name.endswith('controller_node')]
    assert controller[-1].values['estimates_without_motors'] == '0'
