"""The vehicle's own failsafe: timeouts, the onboard hold and land laws flying the real plant,
the bumpless handover back to the commands, and the ground ending it all."""

import numpy as np
import pytest

from uav_payload_core.ground import Ground
from uav_payload_core.layout import N_STATES, PHI, PHYSICAL, THETA, VIRTUAL, Y, Z, ZDOT
from uav_payload_core.model import equilibrium_input
from uav_payload_sim.failsafe import FailsafeSettings, FlightModes, HoverHold, Mode

from ..conftest import one_run_plant

TS = 0.01


def plant_at(params, x0, inputs=PHYSICAL, ground=Ground(0.0, 1.0)):
    return one_run_plant(params, x0, 0, inputs=inputs, Ts=TS, substeps=2, ground=ground)


def fly(plant, modes, steps, command=None, start_s=0.0):
    """Step plant and modes together; command(k) -> external input or None (silence). Returns the inputs."""
    applied = []
    for k in range(steps):
        now = start_s + plant.t
        if command is not None:
            u = command(k)
            if u is not None:
                modes.command(u, now)
        u = modes.input(plant.states[0], now)
        applied.append(u.copy())
        plant.advance([u])
        if plant.touchdown_of(0) is not None and not modes.mode.on_ground:
            modes.touchdown(plant.touchdown_of(0).crashed, plant.t, plant.touchdown_of(0).describe())
    return np.array(applied)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_the_onboard_law_is_a_stabilising_lqr_of_the_model(params, inputs):
    law = HoverHold(params, inputs, 30.0, 2.0)
    assert np.all(law.closed_loop_eigenvalues.real < 0)
    np.testing.assert_array_equal(law.input(np.zeros(N_STATES), np.zeros(N_STATES)), equilibrium_input(params, inputs))


def test_commands_stop_the_vehicle_holds_where_it_was(params):
    x0 = [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    plant = plant_at(params, x0)
    modes = FlightModes(params, PHYSICAL, FailsafeSettings(command_timeout_s=0.1), 0.0)
    # a command that tips the vehicle (the held torque the issue saw flip it), then nothing
    tip = np.array([params.hover_force_n, 0.05])
    fly(plant, modes, 50, lambda k: tip if k < 20 else None)
    entered = [t for t, _, new, _ in modes.transitions if new == Mode.HOLD]  # not the start: that is no entry
    assert entered and entered[0] == pytest.approx(0.19 + 0.1, abs=0.011)  # last command at 0.19 s
    held = np.array(plant.states[0])
    fly(plant, modes, 500)  # 5 s on its own
    assert modes.mode == Mode.HOLD
    assert np.hypot(plant.states[0][Y] - held[Y], plant.states[0][Z] - held[Z]) < 0.05
    assert abs(plant.states[0][PHI]) < 0.01 and abs(plant.states[0][THETA]) < 0.01
    # without it the same held torque turns the vehicle over within 1.2 s
    free = plant_at(params, x0, ground=None)
    for _ in range(120):
        free.advance([tip])
    assert abs(free.states[0, PHI]) > 1.0


@pytest.mark.parametrize(('torque_nm', 'largest_m'), [(0.3, 0.05), (0.7, 0.15)])
def test_the_last_command_held_until_the_timeout_sets_the_excursion(params, torque_nm, largest_m):
    # the bound the live tests use: at hover the roll torque chatters up to 0.7 N m, and the last one
    # is flown for command_timeout_s before the hold, which then brings the vehicle back
    x0 = [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    plant = plant_at(params, x0)
    modes = FlightModes(params, PHYSICAL, FailsafeSettings(command_timeout_s=0.1), 0.0)
    modes.start(0.0, x0)
    modes.command([params.hover_force_n, torque_nm], 0.0)
    distances = []
    for _ in range(300):
        plant.advance([modes.input(plant.states[0], plant.t)])
        distances.append(np.hypot(plant.states[0][Y] - x0[Y], plant.states[0][Z] - x0[Z]))
    assert [new for _, _, new, _ in modes.transitions] == [Mode.EXTERNAL, Mode.HOLD]
    assert largest_m / 3 < max(distances) < largest_m  # the held torque moves it, the hold stops it
    assert distances[-1] < 0.02  # and 3 s later it is back


def test_handover_back_to_the_commands_is_bumpless(params):
    def run(handover_s):
        plant = plant_at(params, [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        modes = FlightModes(params, PHYSICAL, FailsafeSettings(command_timeout_s=0.1, handover_s=handover_s), 0.0)
        # the external controller: a stabilising law of its own, towards another point with a lift bias
        other = HoverHold(params, PHYSICAL, 30.0, 2.0)
        target = np.zeros(N_STATES)
        target[Y], target[Z] = 0.3, 2.2

        def command(k):
            if 30 <= k < 200:
                return None
            return other.input(plant.states[0], target) + [0.3, 0.0]

        return modes, fly(plant, modes, 400, command)

    modes, applied = run(0.5)
    changes = [(round(t, 2), old, new) for t, old, new, _ in modes.transitions]
    assert [c[1:] for c in changes] == [(Mode.HOLD, Mode.EXTERNAL), (Mode.EXTERNAL, Mode.HOLD),
                                        (Mode.HOLD, Mode.HANDOVER), (Mode.HANDOVER, Mode.EXTERNAL)]
    assert changes[2][0] == pytest.approx(2.0) and changes[3][0] == pytest.approx(2.5)
    _, switched = run(0.0)
    jump = np.abs(switched[200] - switched[199])  # what an instant switch does to the inputs
    assert jump[0] > 0.3
    steps = np.abs(np.diff(applied[195:260], axis=0)).max(axis=0)
    assert np.all(steps < 0.1 * jump)


def test_silence_during_the_handover_goes_back_to_the_failsafe(params):
    plant = plant_at(params, [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    modes = FlightModes(params, PHYSICAL, FailsafeSettings(command_timeout_s=0.1, handover_s=1.0), 0.0)
    hover = equilibrium_input(params)
    fly(plant, modes, 200, lambda k: hover if k < 10 or 100 <= k < 120 else None)
    assert [new for _, _, new, _ in modes.transitions] == [Mode.EXTERNAL, Mode.HOLD, Mode.HANDOVER, Mode.HOLD]
    assert modes.failsafe_entries == 2


def test_commands_about_the_timeout_late_do_not_start_and_abort_a_handover_every_step(params):
    # a controller catching up after a stall: each step a command stamped 95 or 105 ms before it
    plant = plant_at(params, [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    modes = FlightModes(params, PHYSICAL, FailsafeSettings(command_timeout_s=0.1, handover_s=0.5), 0.0)
    hover = equilibrium_input(params)
    fly(plant, modes, 30, lambda k: hover if k < 10 else None)
    assert modes.mode == Mode.HOLD and modes.failsafe_entries == 1
    for k in range(40):
        now = plant.t
        modes.command(hover, now - (0.095 if k % 2 else 0.105))
        plant.advance([modes.input(plant.states[0], now)])
    assert modes.mode == Mode.HOLD and modes.failsafe_entries == 1, modes.transitions
    fly(plant, modes, 80, lambda k: hover, start_s=0.0)  # fresh again: the handover, then the commands
    assert [new for _, _, new, _ in modes.transitions][-2:] == [Mode.HANDOVER, Mode.EXTERNAL]
    assert modes.failsafe_entries == 1


def test_land_descends_at_its_speed_and_lands_softly(params):
    plant = plant_at(params, [0.5, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    modes = FlightModes(params, PHYSICAL, FailsafeSettings(command_timeout_s=0.1, loss_action='land',
                                                           land_speed_m_s=0.5), 0.0)
    hover = equilibrium_input(params)
    fly(plant, modes, 150, lambda k: hover if k < 5 else None)
    assert modes.mode == Mode.LAND
    assert plant.states[0][ZDOT] == pytest.approx(-0.5, abs=0.05)
    fly(plant, modes, 1000)
    hit = plant.touchdown_of(0)
    assert modes.mode == Mode.LANDED and not hit.crashed
    assert hit.speed_m_s == pytest.approx(0.5, abs=0.1)
    assert abs(plant.states[0][Y] - 0.5) < 0.05  # straight down
    np.testing.assert_array_equal(modes.input(plant.states[0], plant.t + 10.0), [0.0, 0.0])  # motors off on the ground


def test_cut_falls_and_crashes(params):
    plant = plant_at(params, [0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    modes = FlightModes(params, PHYSICAL, FailsafeSettings(command_timeout_s=0.1, loss_action='cut'), 0.0)
    hover = equilibrium_input(params)
    applied = fly(plant, modes, 200, lambda k: hover if k < 5 else None)
    assert modes.mode == Mode.CRASHED and plant.touchdown_of(0).crashed
    np.testing.assert_array_equal(applied[20], [0.0, 0.0])
    assert [new for _, _, new, _ in modes.transitions] == [Mode.EXTERNAL, Mode.CUT, Mode.CRASHED]


def test_before_the_first_command_it_holds_and_the_first_command_takes_over_at_once(params):
    # wind pushes the vehicle; with no command yet the onboard law holds it where it started (the 0.5 N
    # alone would carry it 1.7 m in 3 s)
    from uav_payload_sim.disturbances import Disturbance
    plant = one_run_plant(params, [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0, Ts=TS, disturbance=Disturbance.of(wind_force_n=[0.5, 0.0]))
    modes = FlightModes(params, PHYSICAL, FailsafeSettings(command_timeout_s=0.1), 0.0)
    modes.start(0.0, plant.states[0])
    fly(plant, modes, 300)
    assert modes.awaiting_first_command and modes.mode == Mode.HOLD and modes.failsafe_entries == 0
    assert abs(plant.states[0][Y]) < 0.2
    u = np.array([params.hover_force_n + 1.0, 0.0])
    applied = fly(plant, modes, 1, lambda k: u, start_s=0.0)
    np.testing.assert_array_equal(applied[0], u)  # no blend from a plant that only waited
    assert modes.mode == Mode.EXTERNAL and modes.transitions[-1][3] == 'first command'


def test_settings_are_checked():
    with pytest.raises(ValueError, match='loss_action'):
        FailsafeSettings(loss_action='pray')
    with pytest.raises(ValueError, match='command_timeout_s'):
        FailsafeSettings(command_timeout_s=0.0)
    with pytest.raises(ValueError, match='handover_s'):
        FailsafeSettings(handover_s=-1.0)
