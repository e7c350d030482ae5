"""The sim node's stepping, without ROS: commands fly from the step their stamp names, stale and
backward commands are refused, a stall is simulated through, the failsafe counts plant time, and
lockstep's watchdog re-sends and times out as the node's contract says."""

import numpy as np
import pytest

from uav_payload_core.config import node_parameters
from uav_payload_core.layout import PHYSICAL
from uav_payload_core.model import equilibrium_input
from uav_payload_core.parameters import SIM_PARAMETERS
from uav_payload_sim.failsafe import FailsafeSettings, FlightModes, Mode
from uav_payload_sim.stepper import LOCKSTEP_RESEND_S, MAX_CATCH_UP_STEPS, CatchUp, LockstepPacer, SimLoop, realtime_due, scheduled_tick_ns

from ..conftest import PARAMS_FILE, one_run_plant

TS_NS = 10_000_000
T0_NS = 1_700_000_000_000_000_000  # a wall-clock start, as in real time


def sim_loop(params, timeout_s=0.1):
    values = node_parameters(PARAMS_FILE, 'sim_node', SIM_PARAMETERS).replace(command_timeout_s=timeout_s)
    plant = one_run_plant(params, [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0, Ts=0.01)
    modes = FlightModes(params, PHYSICAL, FailsafeSettings.from_parameters(values), 0.0)
    loop = SimLoop(plant, modes, TS_NS, timeout_s)
    loop.start(T0_NS)
    return loop


def command_of_step(params, k):
    return equilibrium_input(params) + np.array([0.01 * k, 0.0])


def test_after_a_stall_each_queued_command_flies_from_its_own_step(params):
    loop = sim_loop(params)
    assert loop.command(T0_NS, command_of_step(params, 0)) is None
    loop.advance()
    # the process stalled: five commands arrive at once, for steps 1 to 5
    for k in range(1, 6):
        assert loop.command(T0_NS + k * TS_NS, command_of_step(params, k)) is None
    applied = [loop.advance() for _ in range(5)]
    np.testing.assert_array_equal(applied, [command_of_step(params, k) for k in range(1, 6)])
    assert loop.commands_received == 6 and loop.modes.mode == Mode.EXTERNAL


def test_a_stale_or_backward_command_is_refused_with_its_reason_and_does_not_fly(params):
    # the link drops after step 9; at step 30 a reliable writer re-sends step 12's command, then the
    # controller's fresh one for step 30 comes, then a late one for step 29
    loop = sim_loop(params, timeout_s=0.1)
    for k in range(30):
        if k < 10:
            loop.command(T0_NS + k * TS_NS, command_of_step(params, 0))
        loop.advance()
    assert loop.modes.mode == Mode.HOLD
    assert loop.command(T0_NS + 12 * TS_NS, command_of_step(params, 12)) == 'stale command, 0.18 s behind the plant'
    assert loop.command(T0_NS + 30 * TS_NS, command_of_step(params, 30)) is None
    assert loop.command(T0_NS + 29 * TS_NS, command_of_step(params, 29)) == 'stamp went backwards'
    assert loop.stale_commands == 1 and loop.commands_received == 11
    loop.advance()
    assert loop.modes.mode == Mode.HANDOVER  # the fresh command, blended in from the hold
    np.testing.assert_array_equal(loop.modes.external, command_of_step(params, 30))


def test_silence_counts_in_plant_time_so_a_stall_flown_through_enters_the_failsafe(params):
    # the last command answered step 0; 0.1 s of plant time later the failsafe holds, however fast the
    # steps were advanced on the wall clock
    loop = sim_loop(params, timeout_s=0.1)
    loop.command(T0_NS, command_of_step(params, 0))
    modes = []
    for _ in range(15):
        loop.advance()
        modes.append(loop.modes.mode)
    assert modes[:10] == [Mode.EXTERNAL] * 10 and modes[11:] == [Mode.HOLD] * 4  # step 10: 0.1 s, the edge
    assert loop.modes.failsafe_entries == 1


@pytest.mark.parametrize('behind, due', [(-2, CatchUp(0, 0)), (0, CatchUp(0, 0)), (1, CatchUp(0, 1)),
                                         (MAX_CATCH_UP_STEPS, CatchUp(0, MAX_CATCH_UP_STEPS)),
                                         (MAX_CATCH_UP_STEPS + 1, CatchUp(MAX_CATCH_UP_STEPS, 1)),
                                         (33, CatchUp(32, 1))])
def test_real_time_publishes_a_short_lag_and_flies_a_long_stall_through(params, behind, due):
    loop = sim_loop(params)
    for _ in range(4):
        loop.advance()
    assert realtime_due(loop, T0_NS + (4 + behind) * TS_NS + TS_NS // 3) == due


@pytest.mark.parametrize('late_ns', [0, 1_000, 3_000_000, TS_NS])
def test_a_late_first_tick_starts_the_steps_at_its_due_time_so_no_step_goes_out_before_its_stamp(late_ns):
    # the timer's tick due at D runs its callback late_ns later; the ticks after it come at D + k Ts
    # (so step k, stamped t0 + k Ts, is due at its own tick); a step grid started at the late now would
    # put every later tick late_ns before its step's stamp
    assert scheduled_tick_ns(T0_NS + late_ns, TS_NS - late_ns, TS_NS) == T0_NS


@pytest.mark.parametrize('until', [None, -1, TS_NS + 1])
def test_an_unknown_tick_time_starts_the_steps_now(until):
    assert scheduled_tick_ns(T0_NS, until, TS_NS) == T0_NS


def test_the_lockstep_watchdog_resends_and_times_out_only_once_commands_flow():
    pacer = LockstepPacer(timeout_s=2.0)
    pacer.sent(100.0)
    assert pacer.due(100.0 + 0.9 * LOCKSTEP_RESEND_S, any_command=False) is None
    assert pacer.due(100.0 + 1.1 * LOCKSTEP_RESEND_S, any_command=False) == LockstepPacer.RESEND
    assert pacer.due(100.0 + 1.2 * LOCKSTEP_RESEND_S, any_command=False) is None  # the re-send restarts it
    # step 0 waits for its first command however long: never a timeout without one
    assert pacer.due(130.0, any_command=False) == LockstepPacer.RESEND and pacer.timeouts == 0
    pacer.sent(200.0)
    assert pacer.due(201.9, any_command=True) == LockstepPacer.RESEND
    assert pacer.due(202.1, any_command=True) == LockstepPacer.TIMEOUT
    assert (pacer.resends, pacer.timeouts) == (3, 1)


def test_the_loop_flies_the_plant_as_the_plant_flies_itself(params):
    # lockstep drives the loop command by command: the same states as the plant stepped directly
    loop, direct = sim_loop(params), sim_loop(params).plant
    for k in range(200):
        u = command_of_step(params, k % 7)
        loop.command(loop.step_stamp_ns, u)
        loop.advance()
        direct.advance([u])
    np.testing.assert_array_equal(loop.plant.states[0], direct.states[0])
