import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from naoslam.robot import CameraImage, LaserScan, Pose2D, Pose3D, WalkResult, wrap_angle

finite = st.floats(-10, 10, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)


def test_wrap_angle_scalar_and_array():
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-math.pi) == pytest.approx(-math.pi)
    assert isinstance(wrap_angle(0.5), float)
    np.testing.assert_allclose(wrap_angle(np.array([0.0, 2 * math.pi + 0.1])), [0.0, 0.1], atol=1e-12)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "x", None])
def test_pose2d_rejects_non_finite(bad):
    with pytest.raises(ValueError, match="x"):
        Pose2D(bad, 0.0, 0.0)


@given(finite, finite, angle, finite, finite, angle)
def test_pose2d_compose_between_inverse(x1, y1, t1, x2, y2, t2):
    a, b = Pose2D(x1, y1, t1), Pose2D(x2, y2, t2)
    ab = a.compose(b)
    back = a.between(ab)
    assert back.x == pytest.approx(b.x, abs=1e-9)
    assert back.y == pytest.approx(b.y, abs=1e-9)
    assert wrap_angle(back.theta - b.theta) == pytest.approx(0.0, abs=1e-9)
    ident = a.compose(a.inverse())
    assert math.hypot(ident.x, ident.y) < 1e-9


def test_pose2d_transform_points_matches_compose():
    p = Pose2D(1.0, 2.0, math.pi / 2)
    np.testing.assert_allclose(p.transform_points([[1.0, 0.0]]), [[1.0, 3.0]], atol=1e-12)


@given(finite, finite, finite, angle, st.floats(-1.5, 1.5), angle)
def test_pose3d_matrix_roundtrip(x, y, z, r, p, yw):
    pose = Pose3D(x, y, z, r, p, yw)
    again = Pose3D.from_matrix(pose.matrix())
    np.testing.assert_allclose(again.matrix(), pose.matrix(), atol=1e-9)
    rot = pose.rotation()
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)


def test_pose3d_pitch_down_points_forward_axis_down():
    # REP-103: positive pitch about y turns x toward -z (looking down).
    r = Pose3D(pitch=math.radians(30)).rotation()
    assert (r @ [1, 0, 0])[2] < 0


def _scan(**kw):
    base = dict(angles_rad=[-0.1, 0.0, 0.1], ranges_m=[1.0, np.nan, 2.0], codes=[1000, 0, 2000], stamp_s=1.0)
    base.update(kw)
    return LaserScan(**base)


def test_laserscan_valid_and_points():
    s = _scan()
    assert len(s) == 3
    assert s.valid.tolist() == [True, False, True]
    pts = s.points()
    assert pts[2, 0] == pytest.approx(2 * math.cos(0.1))
    assert np.isnan(pts[1]).all()
    with pytest.raises(ValueError):
        s.ranges_m[0] = 5.0  # frozen arrays


@pytest.mark.parametrize(
    "kw, word",
    [
        (dict(ranges_m=[1.0, 2.0]), "one length"),
        (dict(angles_rad=[0.1, 0.0, -0.1]), "increasing"),
        (dict(ranges_m=[1.0, np.inf, 2.0]), "infinite"),
        (dict(ranges_m=[-1.0, 1.0, 2.0]), "negative"),
        (dict(stamp_s=math.nan), "stamp_s"),
        (dict(codes=[1.5, 0, 2]), "integers"),
        (dict(angles_rad=[[0.0, 1.0, 2.0]]), "1-D"),
        (dict(range_min_m=6.0), "range limits"),
    ],
)
def test_laserscan_rejects(kw, word):
    with pytest.raises(ValueError, match=word):
        _scan(**kw)


def _img(**kw):
    base = dict(bgr=np.zeros((4, 6, 3), np.uint8), stamp_s=0.0, camera="top", fx=5.0, fy=5.0, cx=3.0, cy=2.0)
    base.update(kw)
    return CameraImage(**base)


@pytest.mark.parametrize(
    "kw, word",
    [
        (dict(bgr=np.zeros((4, 6, 3), np.float32)), "uint8"),
        (dict(bgr=np.zeros((4, 6), np.uint8)), "H×W×3"),
        (dict(bgr=np.zeros((0, 6, 3), np.uint8)), "non-empty"),
        (dict(camera="left"), "camera"),
        (dict(fx=0.0), "positive"),
        (dict(cx=math.nan), "cx"),
    ],
)
def test_cameraimage_rejects(kw, word):
    with pytest.raises(ValueError, match=word):
        _img(**kw)


def test_cameraimage_pixel_ray():
    img = _img(camera_pose=Pose3D(0, 0, 0.5, 0, 0, 0))
    # The principal point looks straight ahead, a pixel to its right looks right (negative y).
    np.testing.assert_allclose(img.pixel_ray_robot(3.0, 2.0), [1, 0, 0], atol=1e-12)
    assert img.bearing_of_pixel(6.0, 2.0) == pytest.approx(-math.atan(3.0 / 5.0))
    assert img.pixel_ray_robot(3.0, 4.0)[2] < 0  # lower in the image: below the axis
    assert (img.width, img.height) == (6, 4)


def test_cameraimage_cached_rotation_gives_the_same_rays():
    import dataclasses

    pose = Pose3D(0.05, -0.02, 0.45, 0.03, 0.6, -0.4)
    img = _img(camera_pose=pose)
    m = img.optical_to_robot()
    assert m is img.optical_to_robot() and not m.flags.writeable
    for u, v in [(0.0, 0.0), (3.3, 1.7), (5.9, 3.9)]:
        d = pose.rotation() @ CameraImage.optical_rotation() @ np.array([(u - 3.0) / 5.0, (v - 2.0) / 5.0, 1.0])
        np.testing.assert_allclose(img.pixel_ray_robot(u, v), d / np.linalg.norm(d), rtol=0, atol=4e-16)
    # The cache is no field: another pose gets its own rotation, equality ignores the cache.
    other = dataclasses.replace(img, camera_pose=Pose3D(0, 0, 0.45, 0, 0, 0))
    np.testing.assert_allclose(other.pixel_ray_robot(3.0, 2.0), [1, 0, 0], atol=1e-12)
    assert "_optical_to_robot" not in repr(img)


def test_walkresult_truthiness():
    assert WalkResult(True)
    assert not WalkResult(False, "collision")
