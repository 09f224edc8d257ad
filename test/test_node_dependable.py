"""ocean_node at the defaults a user gets, black box: refused changes change nothing, YAML's `off` starts it, "now"
is the current state under full load, concurrent changes and queries never break it, and it publishes at its rate
from its first message."""
import os
import time

import numpy as np
import pytest
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from sensor_msgs.msg import Image

from ros_harness import Latest, Launcher, ros_parameter, sample_request, wait_for
from water_sim.ros import messages
from water_sim.surfaces.ocean import OceanConfig, build_ocean
from water_sim_interfaces.srv import SampleSurface

pytestmark = [pytest.mark.ros,
              pytest.mark.filterwarnings("ignore:module 'sre_(constants|parse)' is deprecated:DeprecationWarning")]

DOMAIN_BASE = 100 + (os.getpid() % 8) * 10   # a block of its own (test_ocean_node uses 10..89)


@pytest.fixture
def launch(tmp_path):
    """launch(offset, *ros_args) -> (node process, client) on this file's domain block; torn down after."""
    launcher = Launcher(tmp_path)
    yield lambda offset, *args: launcher(DOMAIN_BASE + offset, *args)
    launcher.close()


def test_a_refused_multi_part_change_leaves_the_ocean_and_the_parameters_as_they_were(launch):
    node, client = launch(1)
    heights = Latest()
    client.node.create_subscription(Image, "ocean/height", heights, 5)
    wait_for(client, node, heights)
    atomic = client.node.create_client(SetParametersAtomically, "ocean_node/set_parameters_atomically")
    get = client.node.create_client(GetParameters, "ocean_node/get_parameters")
    sample = client.node.create_client(SampleSurface, "sample_surface")
    request = SetParametersAtomically.Request(parameters=[
        ros_parameter("ocean.wind_speed", 20.0), ros_parameter("sph.enabled", True),
        ros_parameter("sph.tank_length", 1000.0), ros_parameter("sph.tank_height", 1000.0)])
    result = client.call(atomic, request, timeout=120).result
    assert not result.successful and "over limits.memory_mb" in result.reason   # the budget refuses it
    values = client.call(get, GetParameters.Request(names=["ocean.wind_speed", "sph.enabled"])).values
    assert values[0].double_value == 10.0 and values[1].bool_value is False
    # The running ocean is still the default one (U10 = 10 m/s): the library's model at the same time agrees.
    x, y, t = np.array([0.0, 17.0, -40.0]), np.array([0.0, 3.0, 55.0]), 1234.5
    answer = client.call(sample, sample_request("ocean", x, y, t))
    assert answer.success, answer.message
    expected = build_ocean(OceanConfig()).sample(x, y, t).z
    # The same model, but its query reads float32 spline coefficients and its FFTs may run on other threads: the
    # answers agree to ~1e-7 m (measured 6e-8 m at worst); a 20 m/s sea would differ by metres.
    np.testing.assert_allclose(np.array(answer.z), expected, atol=1e-5)
    assert messages.seconds_from_stamp(answer.stamp) == pytest.approx(t, abs=1e-9)
    assert node.alive()


def test_rerun_mode_off_and_integer_doubles_from_the_command_line_and_a_params_file(launch, tmp_path):
    """YAML (also `-p name:=value`) reads `off` as false and `30` as an integer."""
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    rerun.mode: off\n    publish_rate: 20\n"
                      "    ocean.grid_size: 32\n    ocean.patch_size: 64\n    ocean.wind_speed: 5\n"
                      "    ocean.fetch: 10000\n")
    # (a 64 m patch holds this U10 5 m/s, 10 km fetch sea: 8 m peak wavelength; the default's 61 m needs >= 122 m)
    for offset, args in ((2, ("-p", "rerun.mode:=off", "-p", "publish_rate:=20", "-p", "ocean.grid_size:=32",
                              "-p", "ocean.patch_size:=64", "-p", "ocean.wind_speed:=5", "-p", "ocean.fetch:=10000")),
                         (3, ("--params-file", str(params)))):
        node, client = launch(offset, *args)
        heights = Latest()
        client.node.create_subscription(Image, "ocean/height", heights, 5)
        wait_for(client, node, heights, 3)
        get = client.node.create_client(GetParameters, "ocean_node/get_parameters")
        values = client.call(get, GetParameters.Request(names=["rerun.mode", "publish_rate"])).values
        assert values[0].string_value == "off" and values[1].double_value == 20.0


def test_zero_stamp_pool_queries_are_answered_with_their_state_time_under_full_load(launch):
    """Defaults (256^2 FFT ocean at 30 Hz) with the pool and the particle fluid on: the pool's state lags the
    clock; "now" is that state, never a refusal."""
    node, client = launch(4, "-p", "pool.enabled:=true", "-p", "sph.enabled:=true")
    heights = Latest()
    client.node.create_subscription(Image, "pool/height", heights, 5)
    wait_for(client, node, heights, 3)
    sample = client.node.create_client(SampleSurface, "sample_surface")
    stamps = []
    for k in range(60):
        answer = client.call(sample, sample_request("pool", [1.0 + 0.1 * k, 5.0], [1.0, 3.0]))
        assert answer.success, answer.message
        assert len(answer.z) == 2 and np.all(np.isfinite(answer.z))
        stamps.append(messages.seconds_from_stamp(answer.stamp))
    assert stamps[0] > 0.0 and np.all(np.diff(stamps) >= 0.0)
    assert stamps[-1] > stamps[0]   # the pool went on between the queries
    ocean = client.call(sample, sample_request("ocean", [0.0], [0.0]))
    assert ocean.success and abs(messages.seconds_from_stamp(ocean.stamp) - time.time()) < 2.0   # the clock
    assert node.alive()


def test_switching_the_pool_while_querying_it_never_breaks_the_node(launch):
    node, client = launch(5, "-p", "ocean.grid_size:=64", "-p", "pool.enabled:=true", "-p", "publish_rate:=30.0")
    heights = Latest()
    client.node.create_subscription(Image, "ocean/height", heights, 5)
    wait_for(client, node, heights, 2)
    sample = client.node.create_client(SampleSurface, "sample_surface")
    params = client.node.create_client(SetParameters, "ocean_node/set_parameters")
    assert sample.wait_for_service(timeout_sec=30) and params.wait_for_service(timeout_sec=30)
    answers, results = [], []
    for k in range(20):   # queries and switches in flight together: the node runs them in two threads
        queries = [sample.call_async(sample_request("pool", [1.0], [1.0])) for _ in range(5)]
        switch = params.call_async(SetParameters.Request(parameters=[ros_parameter("pool.enabled", k % 2 == 1)]))
        pending = queries + [switch]
        assert client.spin_until(lambda pending=pending: all(f.done() for f in pending), 60.0), node.log()
        answers += [f.result() for f in queries]
        results += switch.result().results
    assert all(r.successful for r in results), [r.reason for r in results if not r.successful]
    for answer in answers:
        assert answer.success or "unknown surface 'pool'" in answer.message, answer.message
    assert any(a.success for a in answers) and any(not a.success for a in answers)
    assert node.alive() and "internal error" not in node.log() and "Traceback" not in node.log()


def test_first_messages_come_at_the_requested_rate_after_the_warm_up(launch):
    """Defaults: 256^2 at 30 Hz. The node makes its first frame and steps before its timer starts and says how
    long that took; from its first message on it publishes at its rate (half of it here bounds what a busy
    2-core CI machine may lose; a cold start used to publish at 0.08 Hz for 12 s)."""
    node, client = launch(6)
    heights = Latest()
    client.node.create_subscription(Image, "ocean/height", heights, 50)
    wait_for(client, node, heights, 31)
    assert "ready in" in node.log()
    arrivals = np.array(heights.arrivals[:31])
    rate = 30 / (arrivals[-1] - arrivals[0])
    assert rate >= 15.0, f"{rate:.1f} Hz over the first 31 messages\n{node.log()}"
    assert np.max(np.diff(arrivals)) < 0.5, np.diff(arrivals)
