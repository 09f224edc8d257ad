"""ocean_node with the sea-state checks of issue 13: a patch that cannot hold the sea's peak is refused at runtime
with the reason, and ocean.amplitudes switches to deterministic amplitudes. One default node for the module."""
import os

import numpy as np
import pytest
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from sensor_msgs.msg import Image

from ros_harness import START_TIMEOUT, Client, Latest, NodeProcess, ros_parameter, sample_request, wait_for
from water_sim.surfaces.ocean import OceanConfig, build_ocean
from water_sim_interfaces.srv import SampleSurface

pytestmark = [pytest.mark.ros, pytest.mark.filterwarnings(
    "ignore:module 'sre_(constants|parse)' is deprecated:DeprecationWarning")]

# Domain ids no other test uses (test_ocean_node 10..90, test_scene 94, test_interfaces 98, test_node_dependable
# 100..179, test_reliability_node 180..227, test_light_node 228..232; the node benchmark 93).
DOMAIN = 95 + os.getpid() % 3


class Running:
    def __init__(self, log_path):
        self.node = NodeProcess(DOMAIN, "-p", "publish_rate:=10.0", log_path=log_path)
        self.client = Client(DOMAIN)
        self.heights = Latest()
        self.client.node.create_subscription(Image, "ocean/height", self.heights, 5)
        node = self.client.node
        self.set = node.create_client(SetParameters, "ocean_node/set_parameters")
        self.atomic = node.create_client(SetParametersAtomically, "ocean_node/set_parameters_atomically")
        self.get = node.create_client(GetParameters, "ocean_node/get_parameters")
        self.sample = node.create_client(SampleSurface, "sample_surface")

    def values(self, *names):
        out = []
        for v in self.client.call(self.get, GetParameters.Request(names=list(names))).values:
            out.append(v.string_value if v.type == ParameterType.PARAMETER_STRING else v.double_value)
        return out

    def publishing(self):
        count = len(self.heights.messages)
        wait_for(self.client, self.node, self.heights, count + 2, timeout=30)

    def close(self):
        self.client.close()
        self.node.stop()


@pytest.fixture(scope="module")
def running(tmp_path_factory):
    r = Running(tmp_path_factory.mktemp("sea_state_node") / "ocean_node.log")
    try:
        wait_for(r.client, r.node, r.heights, timeout=START_TIMEOUT)
        yield r
    finally:
        r.close()


def test_a_sea_whose_peak_the_patch_cannot_hold_is_refused_and_nothing_changes(running):
    # Hs 8 m / Tp 13 s on the default 256 m patch: lambda_p 264 m. As one change (set_parameters applies each
    # parameter on its own, and jonswap_dnv with the default Hs 2 / Tp 8 would fit).
    request = SetParametersAtomically.Request(parameters=[
        ros_parameter("ocean.spectrum", "jonswap_dnv"), ros_parameter("ocean.hs", 8.0),
        ros_parameter("ocean.tp", 13.0)])
    result = running.client.call(running.atomic, request).result
    assert not result.successful
    assert "ocean.patch_size 256 m holds 0.97 peak wavelengths" in result.reason, result.reason
    assert "use ocean.patch_size >= 528 m or a shorter tp" in result.reason, result.reason
    assert running.values("ocean.spectrum", "ocean.hs", "ocean.tp") == ["jonswap", 2.0, 8.0]
    # One parameter through set_parameters: a 100 m patch holds 1.65 of the default sea's 61 m waves.
    results = running.client.call(running.set, SetParameters.Request(
        parameters=[ros_parameter("ocean.patch_size", 100.0)])).results
    assert not results[0].successful and "100 m holds 1.65 peak wavelengths" in results[0].reason, results[0].reason
    assert running.values("ocean.patch_size") == [256.0]
    running.publishing()
    assert running.node.alive(), running.node.log()


def test_deterministic_amplitudes_are_accepted_and_the_ocean_answers_with_them(running):
    results = running.client.call(running.set, SetParameters.Request(
        parameters=[ros_parameter("ocean.amplitudes", "deterministic")])).results
    assert results[0].successful, results[0].reason
    assert running.values("ocean.amplitudes") == ["deterministic"]
    running.publishing()
    x, y, t = np.array([0.0, 17.0, -40.0]), np.array([0.0, 3.0, 55.0]), 1234.5
    answer = running.client.call(running.sample, sample_request("ocean", x, y, t))
    assert answer.success, answer.message
    z = np.array(answer.z)
    # The library's model of the same config: ~1e-7 m apart (float32 spline coefficients, FFT threads, as in
    # test_node_dependable); the rayleigh ocean of the same seed differs by tenths of a metre.
    np.testing.assert_allclose(z, build_ocean(OceanConfig(amplitudes="deterministic")).sample(x, y, t).z, atol=1e-5)
    assert np.abs(z - build_ocean(OceanConfig()).sample(x, y, t).z).max() > 0.05
    assert running.node.alive(), running.node.log()
