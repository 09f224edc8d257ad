"""water_sim_interfaces: the four service types and one real round trip over DDS.

The round trip starts a server in a child process (the same interpreter), so it exercises the
generated C type support, the RMW and discovery, not just the Python classes.
"""
import os
import subprocess
import sys
import textwrap
import threading
import time
import uuid

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from water_sim_interfaces.srv import Disturb, RemoveBody, SampleSurface, SpawnBody

# A domain of its own (ocean_node tests use 10-87, the node benchmark 93), so parallel runs and other tests do not
# see this traffic.
DOMAIN_ID = '98'
ROS_ENV = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_DOMAIN_ID': DOMAIN_ID}

# rclpy imports lark, which imports the deprecated sre_constants / sre_parse (upstream, harmless).
pytestmark = pytest.mark.filterwarnings(
    "ignore:module 'sre_(constants|parse)' is deprecated:DeprecationWarning")

EXPECTED_FIELDS = {
    SampleSurface: (
        {'surface': 'string', 'x': 'sequence<double>', 'y': 'sequence<double>',
         'stamp': 'builtin_interfaces/Time'},
        {'success': 'boolean', 'message': 'string', 'stamp': 'builtin_interfaces/Time', 'z': 'sequence<double>',
         'normal_x': 'sequence<double>', 'normal_y': 'sequence<double>',
         'normal_z': 'sequence<double>', 'velocity_x': 'sequence<double>',
         'velocity_y': 'sequence<double>', 'velocity_z': 'sequence<double>'},
    ),
    Disturb: (
        {'target': 'string', 'x': 'double', 'y': 'double', 'radius': 'double',
         'strength': 'double'},
        {'accepted': 'boolean', 'message': 'string'},
    ),
    SpawnBody: (
        {'name': 'string', 'shape': 'string', 'size': 'double[3]', 'density': 'double',
         'pose': 'geometry_msgs/Pose', 'twist': 'geometry_msgs/Twist', 'surface': 'string'},
        {'success': 'boolean', 'message': 'string', 'id': 'int32'},
    ),
    RemoveBody: (
        {'id': 'int32'},
        {'success': 'boolean', 'message': 'string'},
    ),
}


@pytest.mark.unit
@pytest.mark.parametrize('srv', list(EXPECTED_FIELDS), ids=lambda s: s.__name__)
def test_fields_and_types(srv):
    request_fields, response_fields = EXPECTED_FIELDS[srv]
    assert srv.Request.get_fields_and_field_types() == request_fields
    assert srv.Response.get_fields_and_field_types() == response_fields


@pytest.mark.unit
def test_defaults():
    req = SampleSurface.Request()
    assert (req.stamp.sec, req.stamp.nanosec) == (0, 0)  # zero stamp = "now"
    assert len(req.x) == 0 and len(req.y) == 0
    spawn = SpawnBody.Request()
    assert len(spawn.size) == 3
    assert spawn.pose.orientation.w == 1.0


SERVER = textwrap.dedent('''
    import sys
    import time

    import rclpy
    from water_sim_interfaces.srv import SampleSurface

    service_name, lifetime_s = sys.argv[1], float(sys.argv[2])

    def handle(request, response):
        n = len(request.x)
        if len(request.y) != n:
            response.success = False
            response.message = 'x and y differ in length'
            return response
        response.z = [a + b for a, b in zip(request.x, request.y)]
        response.normal_x = [0.0] * n
        response.normal_y = [0.0] * n
        response.normal_z = [1.0] * n
        response.velocity_x = [0.0] * n
        response.velocity_y = [0.0] * n
        response.velocity_z = [0.0] * n
        response.success = True
        response.message = 'echo:' + request.surface
        return response

    rclpy.init()
    node = rclpy.create_node('sample_surface_echo')
    node.create_service(SampleSurface, service_name, handle)
    print('READY', flush=True)
    deadline = time.monotonic() + lifetime_s  # never outlives a killed parent by long
    while rclpy.ok() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.shutdown()
''')


def _wait_for_line(proc, expected, timeout_s):
    """Read the child's stdout until `expected` appears; return everything read."""
    lines = []
    found = threading.Event()

    def reader():
        for line in proc.stdout:
            lines.append(line)
            if line.strip() == expected:
                found.set()
                return

    threading.Thread(target=reader, daemon=True).start()
    found.wait(timeout_s)
    return found.is_set(), ''.join(lines)


@pytest.fixture
def ros_env(monkeypatch):
    for key, value in ROS_ENV.items():
        monkeypatch.setenv(key, value)  # before rclpy init; restored afterwards


@pytest.fixture
def echo_server(tmp_path, ros_env):
    script = tmp_path / 'sample_surface_echo.py'
    script.write_text(SERVER)
    service_name = '/water_sim_test/sample_surface_' + uuid.uuid4().hex[:8]
    env = dict(os.environ, **ROS_ENV, PYTHONUNBUFFERED='1')
    # Same interpreter as this test, so the ROS wheels' bootstrap variables (if any) stay valid.
    proc = subprocess.Popen(
        [sys.executable, str(script), service_name, '60'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        ready, output = _wait_for_line(proc, 'READY', timeout_s=30)
        if not ready:
            pytest.fail(f'server did not start (rc={proc.poll()}):\n{output}')
        yield service_name
    finally:
        proc.kill()
        proc.wait(timeout=10)
        if proc.stdout:
            proc.stdout.close()


@pytest.mark.ros
def test_sample_surface_round_trip(echo_server):
    context = Context()  # own context: leaves rclpy's default context to other tests
    rclpy.init(context=context, domain_id=int(DOMAIN_ID))
    try:
        node = rclpy.create_node('test_interfaces_client', context=context)
        client = node.create_client(SampleSurface, echo_server)
        assert client.wait_for_service(timeout_sec=20.0), 'service never appeared'

        request = SampleSurface.Request()
        request.surface = 'ocean'
        request.x = [0.5, 1.0, -2.0, 3.25]
        request.y = [1.0, -1.0, 0.25, 0.0]
        request.stamp.sec = 12
        future = client.call_async(request)

        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 20.0
        while not future.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert future.done(), 'no response within 20 s'

        response = future.result()
        assert response.success, response.message
        assert response.message == 'echo:ocean'
        assert list(response.z) == pytest.approx([1.5, 0.0, -1.75, 3.25])
        assert list(response.normal_z) == [1.0] * 4
        assert [len(response.velocity_x), len(response.velocity_y),
                len(response.velocity_z)] == [4, 4, 4]
        executor.shutdown(timeout_sec=5.0)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
