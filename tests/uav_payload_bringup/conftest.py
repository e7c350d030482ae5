"""Fixtures for tests that start the real node processes: an rclpy node in the test process and the suite."""

import os
import random
import time

import pytest
import rclpy

from uav_payload_bringup.launcher import Suite, SuiteConfig
from uav_payload_ros.stalls import StallWatch

from ..conftest import PARAMS_FILE


@pytest.fixture
def ros_node(ros_domain):
    """An rclpy node in its own context, spun by the helpers below."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'test_{os.getpid()}_{random.randint(0, 10**6)}', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    node.spin_for = lambda seconds: spin_for(executor, seconds)
    node.spin_until = lambda predicate, timeout: spin_until(executor, predicate, timeout)
    yield node
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def spin_for(executor, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=min(0.02, max(0.0, end - time.monotonic())))


def spin_until(executor, predicate, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.02)
    return predicate()


@pytest.fixture
def start_suite(tmp_path):
    """start_suite(lockstep=..., record=..., extra=..., nodes=...) -> a running Suite, stopped after the test."""
    suites = []

    def start(lockstep=False, record=True, extra=None, params_file=PARAMS_FILE, name='run', nodes=None):
        config = SuiteConfig(params_file, lockstep=lockstep, record=record, bag_directory=tmp_path / 'bags',
                             bag_name=name, overrides=extra or {}, nodes=nodes)
        suite = Suite(config, log_dir=tmp_path / f'logs_{name}')
        suite.start()
        suites.append(suite)
        return suite

    yield start
    for suite in suites:
        if not suite.stopping:
            suite.stop()


@pytest.fixture
def machine():
    """The machine's own stalls, watched over the test (uav_payload_ros.stalls): machine.stop() -> Stalls."""
    watch = StallWatch().start()
    yield watch
    if watch.stalls is None:
        watch.stop()


def unexplained_failures(windows: list[tuple[str, float, float]], stalls) -> list[tuple[str, float, float]]:
    """Of the loop's failures (analysis.loop_failure_windows), those without a stall of the machine to explain
    them: on this shared VM the hypervisor stops both cores at times (tens of ms, up to seconds), which no
    scheduling inside it helps. A failure while the machine ran is the suite's."""
    return [w for w in windows if not stalls.explains(w[1], w[2])]
