"""Helpers for tests that talk to ocean_node as a user would: the node runs as a separate process (the installed
console script), the test uses its own rclpy context, ROS traffic stays on localhost, each test has its own
ROS_DOMAIN_ID."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

NODE_EXECUTABLE = Path(sys.executable).with_name("ocean_node")
START_TIMEOUT = 180.0   # a first run in a fresh clone compiles the numba kernels (cache=True afterwards)


def node_environment(domain_id: int) -> dict:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id),
               PYTHONUNBUFFERED="1")
    return env


class NodeProcess:
    """ocean_node in a child process; always stopped (SIGINT, then kill) by ``stop``."""

    def __init__(self, domain_id: int, *ros_args: str, log_path: Path):
        self.log_path = log_path
        self._log = open(log_path, "w")
        command = [str(NODE_EXECUTABLE)]
        if ros_args:
            command += ["--ros-args", *ros_args]
        self.process = subprocess.Popen(command, env=node_environment(domain_id), stdout=self._log,
                                        stderr=subprocess.STDOUT)

    def log(self) -> str:
        self._log.flush()
        return self.log_path.read_text()

    def alive(self) -> bool:
        return self.process.poll() is None

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=10)
        self._log.close()


class Client:
    """An rclpy context, node and executor of the test process."""

    def __init__(self, domain_id: int, name: str = "test_client"):
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def call(self, client, request, timeout: float = 30.0):
        if not client.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f"service {client.srv_name} not available")
        future = client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        if not future.done():
            raise TimeoutError(f"no answer from {client.srv_name}")
        return future.result()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class Latest:
    """Subscription callback keeping every message received (with the wall time of arrival)."""

    def __init__(self):
        self.messages = []
        self.arrivals = []

    def __call__(self, msg):
        self.messages.append(msg)
        self.arrivals.append(time.time())

    @property
    def last(self):
        return self.messages[-1] if self.messages else None


class Launcher:
    """launch(domain_id, *ros_args) -> (node process, client); ``close`` tears every one down."""

    def __init__(self, log_dir: Path):
        self._log_dir = log_dir
        self._started = []

    def __call__(self, domain_id: int, *ros_args: str):
        node = NodeProcess(domain_id, *ros_args, log_path=self._log_dir / f"ocean_node_{len(self._started)}.log")
        client = Client(domain_id)
        self._started.append((node, client))
        return node, client

    def close(self) -> None:
        for node, client in self._started:
            client.close()
            node.stop()


def wait_for(client: Client, node: NodeProcess, latest: Latest, count: int = 1, timeout: float = START_TIMEOUT):
    """Spin until ``latest`` holds ``count`` messages; fails with the node's log if it died or nothing came."""
    ok = client.spin_until(lambda: len(latest.messages) >= count or not node.alive(), timeout)
    assert node.alive(), node.log()
    assert ok, f"no message in {timeout} s\n{node.log()}"


def sample_request(surface: str, x, y, stamp=0.0):
    """A SampleSurface request; ``stamp`` in seconds (0: now) or a builtin_interfaces/Time as it is."""
    from water_sim.ros import messages
    from water_sim_interfaces.srv import SampleSurface
    request = SampleSurface.Request(surface=surface)
    request.x, request.y = messages.float64_array(x), messages.float64_array(y)
    request.stamp = stamp if hasattr(stamp, "nanosec") else messages.stamp_from_seconds(stamp)
    return request


def ros_parameter(name: str, value):
    """An rcl_interfaces Parameter of the value's type (bool before int: bool is an int in Python)."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    if isinstance(value, str):
        pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    elif isinstance(value, bool):
        pv = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    elif isinstance(value, int):
        pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    else:
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))
    return Parameter(name=name, value=pv)
