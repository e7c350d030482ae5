"""The middleware settings the suite's node processes run with: one place, used by the project's
launcher and by the launch file.

The suite's participants use UDP and no shared memory (config/fastdds_localhost.xml says why: a
participant joining the host stalled every publish of the suite's processes for up to 0.34 s).
"""

from __future__ import annotations

from collections.abc import Mapping

from uav_payload_core.config import PROJECT_CONFIG_DIR

#: Fast DDS 2.x reads its XML profiles from this file (rmw_fastrtps in Jazzy).
PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
#: 'auto' (default): the project's profile for the discovery range; 'off': the middleware's own
#: defaults (shared memory on); or the path of a profile of your own.
CHOICE_VARIABLE = 'UAV_PAYLOAD_FASTDDS_PROFILE'
LOCALHOST_PROFILE = PROJECT_CONFIG_DIR / 'fastdds_localhost.xml'
NETWORK_PROFILE = PROJECT_CONFIG_DIR / 'fastdds_network.xml'
FAST_DDS_RMWS = ('', 'rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')
RANGES = ('LOCALHOST', 'SUBNET', 'SYSTEM_DEFAULT', 'OFF')


class MiddlewareError(ValueError):
    """The environment asks for a middleware setting that cannot be given."""


def suite_environment(env: Mapping[str, str]) -> dict[str, str]:
    """What to set in the environment of the suite's nodes, on top of env: the discovery range
    (LOCALHOST unless env sets one) and, with Fast DDS, the project's XML profile. A profiles file
    the user set already is kept as it is (and then so is the range)."""
    scope = env.get(RANGE_VARIABLE, '') or 'LOCALHOST'
    if scope not in RANGES:
        msg = f'{RANGE_VARIABLE}={scope!r} is none of {", ".join(RANGES)}'
        raise MiddlewareError(msg)
    out = {RANGE_VARIABLE: scope}
    choice = env.get(CHOICE_VARIABLE, 'auto') or 'auto'
    if (env.get('RMW_IMPLEMENTATION', '') not in FAST_DDS_RMWS or env.get(PROFILES_VARIABLE)
            or choice == 'off' or scope == 'OFF'):
        return out
    if choice != 'auto':
        out[PROFILES_VARIABLE] = choice
        return out
    if scope == 'LOCALHOST':
        # rmw_fastrtps's LOCALHOST sets shared memory and UDP itself, over any profile; the profile
        # gives the same reach (unicast to 127.0.0.1) when the range leaves the transports to it
        out.update({RANGE_VARIABLE: 'SYSTEM_DEFAULT', PROFILES_VARIABLE: str(LOCALHOST_PROFILE)})
    else:
        out[PROFILES_VARIABLE] = str(NETWORK_PROFILE)
    return out
