"""The light through ocean_node, as a user's client sees it: caustics/<surface>/image with its grid_info, a body's
shadow where geometry puts it, the sun changed at runtime, the underwater camera's image, camera_info and pose,
and bad values refused with the reason."""
import math
import os
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import MapMetaData
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image

from ros_harness import Client, Latest, NodeProcess, ros_parameter, wait_for
from water_sim.constants import WATER_REFRACTIVE_INDEX as N
from water_sim.ros import messages
from water_sim_interfaces.srv import RemoveBody, SpawnBody

pytestmark = [pytest.mark.ros,
              pytest.mark.filterwarnings("ignore:module 'sre_(constants|parse)' is deprecated:DeprecationWarning")]

DOMAIN = 228 + os.getpid() % 5     # after test_reliability_node's block (180..227); ROS_DOMAIN_ID stays <= 232
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
CAMERA = dict(x=1.0, y=3.0, z=-0.5, yaw=0.0, pitch=-25.0, fov=90.0, width=320, height=240)
BOX = (1.0, 1.0, 0.4)               # m, sunk on the pool floor (density 2500)
BOX_AT = (4.0, 3.0)


class LightNode:
    def __init__(self, log_path: Path):
        c = CAMERA
        self.node = NodeProcess(DOMAIN, "-p", "pool.enabled:=true", "-p", "caustics.enabled:=true",
                                "-p", "caustics.resolution:=200", "-p", "camera.enabled:=true",
                                "-p", "camera.surface:=pool", "-p", f"camera.position_x:={c['x']}",
                                "-p", f"camera.position_y:={c['y']}", "-p", f"camera.position_z:={c['z']}",
                                "-p", f"camera.pitch:={c['pitch']}", "-p", f"camera.width:={c['width']}",
                                "-p", f"camera.height:={c['height']}", "-p", "camera.rate:=5.0",
                                "-p", "scene.sun_elevation:=60.0", "-p", "scene.sun_azimuth:=0.0",
                                log_path=log_path)
        self.client = Client(DOMAIN)
        n = self.client.node
        self.pool = Latest()
        self.ocean = Latest()
        self.grid_info = {s: Latest() for s in ("ocean", "pool")}
        self.image, self.info, self.pose = Latest(), Latest(), Latest()
        n.create_subscription(Image, "caustics/pool/image", self.pool, 5)
        n.create_subscription(Image, "caustics/ocean/image", self.ocean, 5)
        for s, latest in self.grid_info.items():
            n.create_subscription(MapMetaData, f"caustics/{s}/grid_info", latest, LATCHED)
        n.create_subscription(Image, "camera/image", self.image, 5)
        n.create_subscription(CameraInfo, "camera/camera_info", self.info, 5)
        n.create_subscription(PoseStamped, "camera/pose", self.pose, 5)
        self.set_parameters = n.create_client(SetParameters, "ocean_node/set_parameters")
        self.get_parameters = n.create_client(GetParameters, "ocean_node/get_parameters")
        self.spawn = n.create_client(SpawnBody, "spawn_body")
        self.remove = n.create_client(RemoveBody, "remove_body")
        for latest in (self.image, self.pool, self.ocean):
            wait_for(self.client, self.node, latest)

    def fresh(self, latest: Latest, seconds: float = 1.0):
        """A message that arrived after the next ``seconds`` (state changes are in it)."""
        count = len(latest.messages)
        self.client.spin_until(lambda: False, seconds)
        assert self.client.spin_until(lambda: len(latest.messages) > count, 10.0), self.node.log()[-3000:]
        return latest.last

    def set(self, name, value):
        return self.client.call(self.set_parameters,
                                SetParameters.Request(parameters=[ros_parameter(name, value)])).results[0]

    def close(self):
        self.client.close()
        self.node.stop()


@pytest.fixture(scope="module")
def light_node(tmp_path_factory):
    running = LightNode(tmp_path_factory.mktemp("light_node") / "ocean_node.log")
    yield running
    running.close()


def _map(msg: Image, info: MapMetaData):
    e = messages.image_array(msg)
    assert (info.height, info.width) == e.shape
    xs = info.origin.position.x + (np.arange(info.width) + 0.5) * info.resolution
    ys = info.origin.position.y + (np.arange(info.height) + 0.5) * info.resolution
    return e, *np.meshgrid(xs, ys)


def _refracted(elevation):
    return math.asin(math.cos(math.radians(elevation)) / N)


def test_caustics_topics_carry_loss_free_irradiance_on_their_grid(light_node):
    n = light_node
    assert n.client.spin_until(lambda: all(g.last for g in n.grid_info.values()), 10.0)
    ocean_info, pool_info = n.grid_info["ocean"].last, n.grid_info["pool"].last
    # the ocean's map is its 256 m tile in 200 bins, on the floor at scene.ocean_floor_depth (10 m)
    assert (ocean_info.width, ocean_info.height) == (200, 200)
    assert ocean_info.resolution == pytest.approx(256.0 / 200)
    assert ocean_info.origin.position.z == pytest.approx(-10.0)
    assert pool_info.origin.position.z == pytest.approx(-1.0)         # the pool's floor
    ocean = messages.image_array(n.ocean.last)
    assert n.ocean.last.encoding == "32FC1" and n.ocean.last.header.frame_id == "world"
    # energy: over the periodic tile the mean is the waves' mean Fresnel transmittance over flat water's, within
    # 1% of 1 (slopes of a 2 m sea change T by < 1%), and the waves focus light into a web (max well above 1)
    assert ocean.mean(dtype=np.float64) == pytest.approx(1.0, abs=0.01)
    assert ocean.max() > 1.5 and ocean.min() < 0.7
    # the pool at rest is flat water: exactly 1 where the walls let the sun in
    e, _, _ = _map(n.pool.last, pool_info)
    assert np.count_nonzero(np.abs(e - 1.0) < 1e-5) > 0.6 * e.size


def test_a_sunk_box_shadows_the_floor_as_geometry_says_and_the_sun_moves_it(light_node):
    n = light_node
    request = SpawnBody.Request(name="block", shape="box", density=2500.0, surface="pool")
    request.size = [float(v) for v in BOX]
    request.pose.position.x, request.pose.position.y, request.pose.position.z = *BOX_AT, -0.7
    request.pose.orientation.w = 1.0
    response = n.client.call(n.spawn, request)
    assert response.success, response.message
    try:
        info = n.grid_info["pool"].last
        for elevation in (60.0, 90.0):
            if elevation != 60.0:
                assert n.set("scene.sun_elevation", elevation).successful
            n.fresh(n.pool, 3.0)   # sunk and settled; the sun's change in force
            e, gx, gy = _map(n.pool.last, info)
            shadow = e < 0.05
            # geometry: the box on the floor shades its footprint plus the footprint swept along the refracted
            # ray (horizontal, away from the sun at azimuth 0: -x) over its height: L W + H tan(theta_t) W
            sweep = BOX[2] * math.tan(_refracted(elevation))
            expected = BOX[0] * BOX[1] + sweep * BOX[1]
            near = (np.abs(gx - BOX_AT[0]) < 2.0) & (np.abs(gy - BOX_AT[1]) < 2.0)
            area = np.count_nonzero(shadow & near) * info.resolution ** 2
            # the map's bins are 5 cm: the shadow's outline (perimeter ~4.3 m) is known to within a bin
            assert area == pytest.approx(expected, abs=4.5 * info.resolution), (elevation, area, expected)
            # the shadow lies on the side away from the sun
            cx = gx[shadow & near].mean()
            assert cx == pytest.approx(BOX_AT[0] - 0.5 * sweep, abs=2 * info.resolution)
    finally:
        n.set("scene.sun_elevation", 60.0)
        n.client.call(n.remove, RemoveBody.Request(id=response.id))


def test_the_camera_publishes_an_image_its_camera_info_reprojects(light_node):
    n = light_node
    c = CAMERA
    info, image = n.fresh(n.info), n.image.last
    assert image.encoding == "rgb8" and (image.width, image.height) == (c["width"], c["height"])
    assert info.header.frame_id == image.header.frame_id == "camera_optical"
    assert info.header.stamp == image.header.stamp
    fx, cx, fy, cy = info.k[0], info.k[2], info.k[4], info.k[5]
    assert fx == pytest.approx(0.5 * c["width"] / math.tan(math.radians(0.5 * c["fov"])))   # 90 deg: 160 px
    assert (cx, cy) == ((c["width"] - 1) / 2, (c["height"] - 1) / 2) and fy == fx
    assert list(info.p) == pytest.approx([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0])
    pose = n.pose.last.pose
    assert (pose.position.x, pose.position.y, pose.position.z) == pytest.approx((c["x"], c["y"], c["z"]))
    before = _rgb(image)
    # a box dropped in front of the camera appears where camera_info and the pose put its top's centre
    request = SpawnBody.Request(name="marker", shape="box", density=2500.0, surface="pool")
    request.size = [0.5, 0.5, 0.3]
    request.pose.position.x, request.pose.position.y, request.pose.position.z = 3.0, 3.0, -0.85
    request.pose.orientation.w = 1.0
    response = n.client.call(n.spawn, request)
    assert response.success, response.message
    try:
        n.fresh(n.image, 3.0)
        after = _rgb(n.image.last)
        q = pose.orientation
        rotation = _matrix(q.w, q.x, q.y, q.z)        # world from optical
        top = np.array([3.0, 3.0, -1.0 + 0.3])        # the top face's centre, resting on the 1 m floor
        p = rotation.T @ (top - np.array([c["x"], c["y"], c["z"]]))
        u, v = fx * p[0] / p[2] + cx, fy * p[1] / p[2] + cy
        assert 0 <= u < c["width"] and 0 <= v < c["height"]
        changed = np.abs(after - before).sum(axis=2) > 30
        assert changed[int(round(v)), int(round(u))]
        # and the pixels that changed are around there (the box and its shadow behind it): within 40 px
        rows, cols = np.nonzero(changed)
        assert abs(np.median(cols) - u) < 40 and abs(np.median(rows) - v) < 40
    finally:
        n.client.call(n.remove, RemoveBody.Request(id=response.id))


def _rgb(msg: Image) -> np.ndarray:
    return np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.width, 3).astype(np.int32)


def _matrix(w, x, y, z) -> np.ndarray:
    """Rotation matrix of a unit quaternion."""
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@pytest.mark.parametrize("name, value, reason", [
    ("scene.sun_elevation", 100.0, "scene.sun_elevation"),
    ("scene.sun_azimuth", math.nan, "scene.sun_azimuth"),
    ("scene.absorption_scale", -1.0, "scene.absorption_scale"),
    ("caustics.resolution", 5000, "caustics.resolution"),
    ("camera.position_z", 0.5, "under the water"),
    ("camera.position_z", -1.5, "under the water"),       # below the pool's 1 m floor
    ("camera.position_x", 50.0, "outside the pool"),
    ("camera.surface", "moon", "camera.surface"),
    ("camera.width", 0, "camera.width"),
    ("camera.fov", 180.0, "camera.fov"),
])
def test_bad_light_values_are_refused_with_the_reason_and_change_nothing(light_node, name, value, reason):
    n = light_node
    before = n.client.call(n.get_parameters, GetParameters.Request(names=[name])).values[0]
    result = n.set(name, value)
    assert not result.successful and reason in result.reason, result.reason
    after = n.client.call(n.get_parameters, GetParameters.Request(names=[name])).values[0]
    assert after == before
    assert n.node.alive()
    n.fresh(n.image)   # still rendering
