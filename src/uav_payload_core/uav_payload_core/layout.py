"""The state, measurement and input layouts, defined once.

State x = [y, ydot, z, zdot, theta, thetadot, phi, phidot] (x1..x8 of the seed paper):
UAV position y, z (m), payload link angle theta from the downward vertical (rad),
UAV roll phi (rad), and their rates.
"""

from __future__ import annotations

Y, YDOT, Z, ZDOT, THETA, THETADOT, PHI, PHIDOT = range(8)
N_STATES = 8
#: Name and unit of each state entry, in state order.
STATE_NAMES: tuple[str, ...] = ('y', 'ydot', 'z', 'zdot', 'theta', 'thetadot', 'phi', 'phidot')
STATE_UNITS: tuple[str, ...] = ('m', 'm/s', 'm', 'm/s', 'rad', 'rad/s', 'rad', 'rad/s')

#: Joint names of the JointState topics, in message order.
JOINT_NAMES: tuple[str, ...] = ('y', 'z', 'theta', 'phi')
#: State index of each joint's position and velocity.
POSITION_INDEX: tuple[int, ...] = (Y, Z, THETA, PHI)
VELOCITY_INDEX: tuple[int, ...] = (YDOT, ZDOT, THETADOT, PHIDOT)
#: The sensors measure the four positions.
MEASURED_INDEX: tuple[int, ...] = POSITION_INDEX
N_MEASUREMENTS = len(MEASURED_INDEX)

PHYSICAL = 'physical'
VIRTUAL = 'virtual'
#: Input convention -> names of the input vector's entries.
INPUT_NAMES: dict[str, tuple[str, ...]] = {
    PHYSICAL: ('lift_force_n', 'roll_torque_nm'),
    VIRTUAL: ('v1_n', 'v2_n', 'roll_torque_nm'),
}
INPUT_CONVENTIONS: tuple[str, ...] = (PHYSICAL, VIRTUAL)


def n_inputs(inputs: str) -> int:
    """Length of the input vector for an input convention."""
    try:
        return len(INPUT_NAMES[inputs])
    except KeyError:
        msg = f'unknown input convention {inputs!r}; expected one of {INPUT_CONVENTIONS}'
        raise ValueError(msg) from None


def joint_vectors(x) -> tuple[list[float], list[float]]:
    """Split a state into JointState (position, velocity) lists in JOINT_NAMES order."""
    return [float(x[i]) for i in POSITION_INDEX], [float(x[i]) for i in VELOCITY_INDEX]


def state_from_joints(position, velocity) -> list[float]:
    """Inverse of joint_vectors: a state list from JointState position and velocity."""
    x = [0.0] * N_STATES
    for k, i in enumerate(POSITION_INDEX):
        x[i] = float(position[k])
    for k, i in enumerate(VELOCITY_INDEX):
        x[i] = float(velocity[k])
    return x
