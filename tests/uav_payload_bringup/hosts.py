"""Two hosts inside this machine for the multi-host tests: network namespaces joined by a veth pair,
each with its own address, its loopback up, and the ROS 2 environment a real host would have."""

from __future__ import annotations

import os
import shutil
import subprocess
import time

GROUND, VEHICLE = 'ground', 'vehicle'


class HostsUnavailable(RuntimeError):
    """Namespaces cannot be made here (not root, no `ip`, or the kernel refuses)."""


class TwoHosts:
    """'ground' (10.231.<k>.1) and 'vehicle' (10.231.<k>.2) joined by a veth pair; link(False) cuts it."""

    def __init__(self, tag: int) -> None:
        self.tag = tag % 250
        suffix = f'{os.getpid() % 10000}_{self.tag}'
        self.netns = {GROUND: f'uavp_g{suffix}', VEHICLE: f'uavp_v{suffix}'}
        self.device = {GROUND: f'uvg{suffix}', VEHICLE: f'uvv{suffix}'}
        self.address = {GROUND: f'10.231.{self.tag}.1', VEHICLE: f'10.231.{self.tag}.2'}
        self.events: list[tuple[float, str]] = []  # (wall time s, 'down' or 'up')

    @staticmethod
    def _ip(*args: str) -> None:
        done = subprocess.run(['ip', *args], capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise HostsUnavailable(f"`ip {' '.join(args)}` failed: {done.stderr.strip()}")

    def create(self) -> TwoHosts:
        if os.geteuid() != 0:
            raise HostsUnavailable('network namespaces need root (CI runs as root)')
        if shutil.which('ip') is None:
            raise HostsUnavailable('no `ip` (iproute2) on this machine')
        try:
            for host in (GROUND, VEHICLE):
                self._ip('netns', 'add', self.netns[host])
            self._ip('link', 'add', self.device[GROUND], 'type', 'veth', 'peer', 'name', self.device[VEHICLE])
            for host in (GROUND, VEHICLE):
                self._ip('link', 'set', self.device[host], 'netns', self.netns[host])
                self._ip('-n', self.netns[host], 'addr', 'add', f'{self.address[host]}/24', 'dev', self.device[host])
                self._ip('-n', self.netns[host], 'link', 'set', self.device[host], 'up')
                self._ip('-n', self.netns[host], 'link', 'set', 'lo', 'up')
        except HostsUnavailable:
            self.destroy()
            raise
        return self

    def destroy(self) -> None:
        for host in (GROUND, VEHICLE):
            subprocess.run(['ip', 'netns', 'delete', self.netns[host]], capture_output=True, check=False)

    def link(self, up: bool) -> float:
        """Bring the link up or down (the ground side's end, as a cable or a radio would); returns the wall
        time at which it was asked to (the change is in effect by the time `ip` returns)."""
        t = time.time()
        self._ip('-n', self.netns[GROUND], 'link', 'set', self.device[GROUND], 'up' if up else 'down')
        self.events.append((t, 'up' if up else 'down'))
        return t

    def prefix(self, host: str) -> tuple[str, ...]:
        """The command prefix that runs a process on the host."""
        return ('ip', 'netns', 'exec', self.netns[host])

    def env(self, host: str) -> dict[str, str]:
        """What the README tells a user to set on each host: discovery on the subnet, the other host as a peer."""
        other = VEHICLE if host == GROUND else GROUND
        env = dict(os.environ)
        env.update(ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', ROS_STATIC_PEERS=self.address[other],
                   PYTHONUNBUFFERED='1')
        return env
