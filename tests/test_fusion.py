"""Camera–laser fusion (naoslam.fusion): matching, parallax, noise model, the laser-query saving."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from naoslam.fusion import (
    DetectionLike,
    FusionParams,
    FusionResult,
    Observer,
    NoiseParams,
    bearing_from,
    camera_to_robot,
    match,
    observation_noise,
    range_sigma,
)
from naoslam.laser import URG04LX_STEP_RAD, LaserParams, clusters_in_robot_frame, extract_clusters
from naoslam.robot import LaserScan, Pose3D
from naoslam.testing import KinematicRobot, raycast_discs, urg04lx_geometry


@dataclass(frozen=True)
class Det:
    """The four attributes fusion relies on (naoslam.vision's Detection has more)."""

    bearing_rad: float
    angular_width_rad: float
    is_landmark: bool
    score: float = 0.9


ANGLES = urg04lx_geometry()
CAM_XY = np.array([0.05, 0.0])  # KinematicRobot's camera; NAO's CameraTop is 5.9 cm ahead of the head


def raycast(discs, origin=(0.0, 0.0)):
    best = raycast_discs(discs, ANGLES, origin)
    return np.where(np.isfinite(best), np.round(best, 3), np.nan)


def robot_clusters(discs, radius=None, params=LaserParams()):
    """Clusters in the robot frame of discs seen by a laser at the robot origin."""
    r = raycast(discs)
    codes = np.where(np.isnan(r), 0, np.round(np.nan_to_num(r) * 1000)).astype(np.int64)
    scan = LaserScan(ANGLES, r, codes, 0.0, Pose3D(0.0, 0.0, 0.6))
    return clusters_in_robot_frame(extract_clusters(scan, params=params, radius_m=radius), scan)


def seen(disc, is_landmark, cam=CAM_XY):
    """The detection a perfect camera at `cam` makes of a disc."""
    d = np.array(disc[:2]) - cam
    dist = math.hypot(*d)
    return Det(math.atan2(d[1], d[0]), 2.0 * math.asin(disc[2] / dist), is_landmark)


# ---------------------------------------------------------------------------
# noise model
# ---------------------------------------------------------------------------

def test_range_sigma_follows_the_datasheet():
    assert range_sigma(0.3) == pytest.approx(0.010)
    assert range_sigma(1.0) == pytest.approx(0.010)
    assert range_sigma(2.5) == pytest.approx(0.025)
    assert range_sigma(4.0) == pytest.approx(0.040)


def test_observation_noise_adds_the_centre_uncertainty():
    R0 = observation_noise(0.8, 0.3)
    assert R0[0, 0] == pytest.approx(0.010 ** 2)
    assert R0[1, 1] == pytest.approx((URG04LX_STEP_RAD / math.sqrt(12)) ** 2)
    assert R0[0, 1] == 0.0
    # an isotropic centre uncertainty σc adds σc² in range and (σc/r)² in bearing
    sc = 0.02
    R = observation_noise(0.8, 0.3, sc ** 2 * np.eye(2))
    assert R[0, 0] == pytest.approx(0.010 ** 2 + sc ** 2)
    assert R[1, 1] == pytest.approx(R0[1, 1] + (sc / 0.8) ** 2)
    assert R[0, 1] == pytest.approx(0.0, abs=1e-15)
    # an uncertainty along the line of sight only goes to range
    b = 0.3
    u = np.array([math.cos(b), math.sin(b)])
    Ru = observation_noise(0.8, b, sc ** 2 * np.outer(u, u))
    assert Ru[0, 0] == pytest.approx(0.010 ** 2 + sc ** 2)
    assert Ru[1, 1] == pytest.approx(R0[1, 1])
    # beyond 1 m the relative accuracy applies
    assert observation_noise(3.0, 0.0)[0, 0] == pytest.approx(0.03 ** 2)
    custom = observation_noise(0.5, 0.0, noise=NoiseParams(sigma_range_m=0.03))
    assert custom[0, 0] == pytest.approx(0.03 ** 2)


@pytest.mark.parametrize("args, name", [
    ((0.0, 0.0), "range_m"), ((-1.0, 0.0), "range_m"), ((math.nan, 0.0), "range_m"),
    ((1.0, math.inf), "bearing_rad"), ((1.0, "0"), "bearing_rad"),
])
def test_observation_noise_bad_input(args, name):
    with pytest.raises(ValueError, match=name):
        observation_noise(*args)


def test_observation_noise_bad_centre_cov():
    with pytest.raises(ValueError, match="centre_cov"):
        observation_noise(1.0, 0.0, np.eye(3))
    with pytest.raises(ValueError, match="centre_cov"):
        observation_noise(1.0, 0.0, np.array([[1.0, 0.0], [0.0, np.nan]]))
    with pytest.raises(ValueError, match="centre_cov"):
        observation_noise(1.0, 0.0, np.array([[1.0, 2.0], [2.0, 1.0]]))  # not PSD
    with pytest.raises(ValueError, match="sigma_range_m"):
        NoiseParams(sigma_range_m=0.0)


# ---------------------------------------------------------------------------
# parallax
# ---------------------------------------------------------------------------

def test_camera_to_robot_inverts_bearing_from():
    rng = np.random.default_rng(1)
    for _ in range(50):
        p = rng.uniform(-2, 2, 2)
        cam = rng.uniform(-0.1, 0.1, 2)
        r, b = camera_to_robot(bearing_from(p, cam), math.hypot(*(p - cam)), cam)
        assert r == pytest.approx(math.hypot(*p), abs=1e-12)
        assert b == pytest.approx(math.atan2(p[1], p[0]), abs=1e-12)
    with pytest.raises(ValueError, match="coincides"):
        bearing_from((0.1, 0.0), (0.1, 0.0))
    with pytest.raises(ValueError, match="camera_xy"):
        camera_to_robot(0.0, 1.0, (0.0, math.nan))
    with pytest.raises(ValueError, match="distance_m"):
        camera_to_robot(0.0, -1.0, (0.0, 0.0))


def test_parallax_correction_matches_a_near_landmark_off_axis():
    """A landmark at 0.35 m, 45° left: the camera 5 cm ahead sees it 6° further left."""
    disc = (0.25, 0.25, 0.03)
    clusters = robot_clusters([disc], radius=0.03)
    det = seen(disc, True)
    naive = det.bearing_rad - clusters[0].centre_bearing_rad
    assert abs(naive) > math.radians(5.0)
    tight = FusionParams(bearing_tolerance_rad=math.radians(0.5))
    # with the correction it matches even with a tight tolerance ...
    result = match([Det(det.bearing_rad, 0.0, True)], clusters, camera_xy=CAM_XY, params=tight)
    assert len(result.observations) == 1
    assert abs(result.observations[0].bearing_residual_rad) < math.radians(0.5)
    # ... and without it (the camera taken to sit at the laser) it does not
    result0 = match([Det(det.bearing_rad, 0.0, True)], clusters, camera_xy=(0.0, 0.0), params=tight)
    assert result0.observations == ()
    assert len(result0.unmatched_detections) == 1


# ---------------------------------------------------------------------------
# matching
# ---------------------------------------------------------------------------

def test_two_landmarks_and_a_distractor():
    """The paper's §4.2 scene: landmarks become observations, the white box an obstacle."""
    lm1, lm2, box = (0.55, 0.45, 0.04), (0.75, -0.3, 0.04), (0.6, 0.0, 0.06)
    clusters = robot_clusters([lm1, lm2, box], radius=0.04)
    assert len(clusters) == 3
    dets = [seen(lm1, True), seen(box, False), seen(lm2, True)]
    result = match(dets, clusters, camera_xy=CAM_XY)
    assert isinstance(result, FusionResult) and result.laser_queried
    assert len(result.observations) == 2
    for obs, truth, det in zip(result.observations, (lm1, lm2), (dets[0], dets[2])):
        assert obs.detection is det
        assert obs.range_m == pytest.approx(math.hypot(truth[0], truth[1]), abs=0.005)
        assert obs.bearing_rad == pytest.approx(math.atan2(truth[1], truth[0]), abs=0.01)
        assert obs.range_m == pytest.approx(obs.cluster.centre_range_m)
        assert np.all(np.linalg.eigvalsh(obs.R) > 0)
        assert abs(obs.bearing_residual_rad) <= obs.tolerance_rad
    assert len(result.obstacles) == 1
    assert result.obstacles[0].centroid_xy[0] == pytest.approx(box[0] - box[2], abs=0.03)
    assert result.unmatched_detections == ()
    assert result.nearest_obstacle_m == pytest.approx(result.obstacles[0].min_range_m)
    assert result.nearest_object_m <= result.nearest_obstacle_m


def test_only_landmarks_are_observed_and_unranged_detections_are_reported():
    lm_far = (1.6, 0.2, 0.04)  # beyond the paper's 1 m laser window
    box = (0.5, -0.2, 0.06)
    clusters = robot_clusters([lm_far, box])
    assert len(clusters) == 1
    result = match([seen(lm_far, True), seen(box, False)], clusters, camera_xy=CAM_XY)
    assert result.observations == ()
    assert len(result.unmatched_detections) == 1
    assert result.unmatched_detections[0].bearing_rad == pytest.approx(seen(lm_far, True).bearing_rad)
    assert len(result.obstacles) == 1


def test_recognised_distractor_keeps_its_cluster():
    """A landmark the laser cannot range, beside a box it can: the landmark does not get the box."""
    lm_far = (1.5, 0.12, 0.04)
    box = (0.6, 0.0, 0.05)
    clusters = robot_clusters([lm_far, box])
    wide = FusionParams(bearing_tolerance_rad=math.radians(8.0))
    alone = match([seen(lm_far, True)], clusters, camera_xy=CAM_XY, params=wide)
    assert len(alone.observations) == 1  # the tolerance alone admits the wrong pair ...
    both = match([seen(lm_far, True), seen(box, False)], clusters, camera_xy=CAM_XY, params=wide)
    assert both.observations == ()  # ... but the box's own detection claims its cluster
    assert len(both.unmatched_detections) == 1


def test_size_gate_rejects_a_near_obstacle_for_a_far_landmark():
    lm_far = (1.5, 0.12, 0.04)
    box = (0.6, 0.0, 0.05)
    clusters = robot_clusters([lm_far, box])
    wide = FusionParams(bearing_tolerance_rad=math.radians(8.0), landmark_width_m=0.08)
    result = match([seen(lm_far, True)], clusters, camera_xy=CAM_XY, params=wide)
    assert result.observations == ()
    # the same gate accepts the right object at the right distance
    lm = (0.7, 0.1, 0.04)
    ok = match([seen(lm, True)], robot_clusters([lm]), camera_xy=CAM_XY, params=wide)
    assert len(ok.observations) == 1


def test_size_gate_rejects_a_wall():
    ranges = np.where(np.abs(ANGLES) < 0.5, 0.8 / np.cos(ANGLES), np.nan)
    codes = np.where(np.isnan(ranges), 0, np.round(np.nan_to_num(ranges) * 1000)).astype(np.int64)
    scan = LaserScan(ANGLES, np.round(ranges, 3), codes, 0.0)
    clusters = clusters_in_robot_frame(extract_clusters(scan), scan)
    assert len(clusters) == 1 and clusters[0].extent_m > 0.5
    det = Det(0.0, 0.1, True)
    assert len(match([det], clusters).observations) == 1
    assert match([det], clusters, params=FusionParams(landmark_width_m=0.08)).observations == ()


def test_one_cluster_per_detection_best_bearing_wins():
    a, b = (0.7, 0.1, 0.03), (0.7, -0.15, 0.03)
    clusters = robot_clusters([a, b], radius=0.03)
    assert len(clusters) == 2
    wide = FusionParams(bearing_tolerance_rad=0.5)
    result = match([seen(a, True), seen(b, True)], clusters, camera_xy=CAM_XY, params=wide)
    assert len(result.observations) == 2
    for o, truth in zip(result.observations, (a, b)):
        assert o.cluster.centre_xy == pytest.approx(truth[:2], abs=0.003)
    for o in result.observations:
        assert abs(o.bearing_residual_rad) < 0.02
    # two detections, one cluster: only the nearer in bearing is paired
    one = match([seen(a, True), Det(seen(a, True).bearing_rad + 0.1, 0.05, True)], clusters[1:], camera_xy=CAM_XY,
                params=wide)
    assert len(one.observations) == 1 and len(one.unmatched_detections) == 1
    assert one.observations[0].detection.bearing_rad == pytest.approx(seen(a, True).bearing_rad)


def test_nothing_to_match():
    clusters = robot_clusters([(0.5, 0.0, 0.05)])
    r = match([], clusters)
    assert r.observations == () and len(r.obstacles) == 1 and r.unmatched_detections == ()
    r2 = match([Det(0.0, 0.1, True)], ())
    assert r2.observations == () and r2.obstacles == () and len(r2.unmatched_detections) == 1
    assert r2.nearest_obstacle_m == math.inf


def test_match_bad_input():
    clusters = robot_clusters([(0.5, 0.0, 0.05)])
    with pytest.raises(ValueError, match=r"detections\[0\].bearing_rad"):
        match([Det(math.nan, 0.1, True)], clusters)
    with pytest.raises(ValueError, match=r"detections\[1\].angular_width_rad"):
        match([Det(0.0, 0.1, True), Det(0.0, -0.1, True)], clusters)
    with pytest.raises(ValueError, match=r"detections\[0\].is_landmark"):
        match([Det(0.0, 0.1, "yes")], clusters)
    # A rejected candidate may come undescribed (NaN score, RecognizerConfig.describe_rejected off); a landmark not.
    assert match([Det(0.0, 0.1, False, math.nan)], clusters).observations == ()
    with pytest.raises(ValueError, match=r"detections\[0\].score"):
        match([Det(0.0, 0.1, True, math.nan)], clusters)
    with pytest.raises(ValueError, match=r"detections\[0\].score"):
        match([Det(0.0, 0.1, False, math.inf)], clusters)
    with pytest.raises(ValueError, match=r"detections\[0\]"):
        match([(0.0, 0.1, True, 0.9)], clusters)
    with pytest.raises(ValueError, match="detections"):
        match(Det(0.0, 0.1, True), clusters)
    with pytest.raises(ValueError, match=r"clusters\[0\]"):
        match([], ["cluster"])
    sensor_frame = extract_clusters(LaserScan(ANGLES, raycast([(0.5, 0.0, 0.05)]),
                                              np.nan_to_num(raycast([(0.5, 0.0, 0.05)]) * 1000).astype(int), 0.0))
    with pytest.raises(ValueError, match="robot frame"):
        match([], sensor_frame)
    with pytest.raises(ValueError, match="camera_xy"):
        match([], clusters, camera_xy=(0.0,))
    with pytest.raises(ValueError, match="params"):
        match([], clusters, params=LaserParams())
    with pytest.raises(ValueError, match="size_ratio_max"):
        FusionParams(size_ratio_max=1.0)
    with pytest.raises(ValueError, match="landmark_width_m"):
        FusionParams(landmark_width_m=-0.1)


def test_protocol_is_duck_typed():
    assert isinstance(Det(0.0, 0.1, True), DetectionLike)
    assert not isinstance((0.0, 0.1, True), DetectionLike)


# ---------------------------------------------------------------------------
# the Fuser on a robot
# ---------------------------------------------------------------------------

class CountingRobot(KinematicRobot):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.scans = 0

    def getScan(self):
        self.scans += 1
        return super().getScan()


def oracle(robot, landmarks):
    """A recogniser that knows the world: the detections a perfect camera would make."""

    def recognise(image):
        cam = np.array([image.camera_pose.x, image.camera_pose.y])
        pose = robot.ground_truth()
        out = []
        for disc in robot._discs:
            local = pose.inverse().transform_points([[disc.x, disc.y]])[0]
            b = math.atan2(*(local - cam)[::-1])
            if abs(b) < math.radians(30):  # in the camera's field of view
                out.append(seen((local[0], local[1], disc.radius), (disc.x, disc.y) in landmarks, cam))
        return out

    return recognise


def test_observer_queries_the_laser_only_for_landmarks():
    landmarks = {(0.8, 0.3)}
    robot = CountingRobot(discs=[(0.8, 0.3, 0.04), (0.7, -0.25, 0.06)])
    observer = Observer(oracle(robot, landmarks), landmark_radius_m=0.04)
    robot.walkTo(0.0, 0.0, -0.55)  # look right: only the box in the camera's view
    r1 = observer.look(robot)
    assert not r1.laser_queried and r1.observations == () and r1.scan_stamp_s is None
    assert (observer.images, observer.laser_queries, robot.scans) == (1, 0, 0)
    robot.walkTo(0.0, 0.0, 0.55)  # back to the front: both in view
    r2 = observer.look(robot)
    assert r2.laser_queried and robot.scans == 1
    assert (observer.images, observer.laser_queries) == (2, 1)
    assert len(r2.observations) == 1
    obs = r2.observations[0]
    assert obs.range_m == pytest.approx(math.hypot(0.8, 0.3), abs=0.005)
    assert obs.bearing_rad == pytest.approx(math.atan2(0.3, 0.8), abs=0.01)
    assert len(r2.obstacles) == 1
    assert r2.image_stamp_s < r2.scan_stamp_s
    # The result carries what the look saw; nothing is stashed on the observer.
    assert len(r2.detections) == 2 and sum(d.is_landmark for d in r2.detections) == 1
    assert obs.cluster is not None and obs.detection is r2.detections[[d.is_landmark for d in r2.detections].index(True)]
    assert r2.coverage is not None and r1.coverage is None and len(r1.detections) == 1
    assert not any(k.startswith("last_") for k in vars(observer))


def test_observer_always_scan_counts_every_look():
    robot = CountingRobot(discs=[(0.7, -0.25, 0.06)])
    observer = Observer(oracle(robot, set()), always_scan=True)
    for _ in range(3):
        r = observer.look(robot)
        assert r.laser_queried and r.observations == () and len(r.obstacles) == 1
    assert observer.laser_queries == robot.scans == 3


def test_observer_gives_the_navigator_its_observation():
    from naoslam.fusion import LandmarkReading, Look

    robot = CountingRobot(discs=[(0.8, 0.3, 0.04), (0.7, -0.25, 0.06)])
    observer = Observer(oracle(robot, {(0.8, 0.3)}), landmark_radius_m=0.04)
    nav = observer.observe(robot)
    assert isinstance(nav, Look)
    assert nav.laser_queried and (nav.detections, nav.recognised) == (2, 1)
    (reading,) = nav.landmarks
    assert isinstance(reading, LandmarkReading)
    assert reading.range_m == pytest.approx(math.hypot(0.8, 0.3), abs=0.005)
    assert reading.radius_m == 0.04 and reading.R.shape == (2, 2) and reading.points.shape[1] == 2
    assert nav.obstacle_points.shape[1] == 2 and len(nav.obstacle_points) > 5
    assert np.all(np.hypot(*nav.obstacle_points.T) < 0.8)  # the box's face, not the landmark's
    assert nav.robot_time_s > 0 and nav.recognition_wall_s >= 0
    # Where the scan looked: the laser's window about its pose; the obstacle's points are inside it.
    assert nav.coverage is not None and nav.coverage.x_m == robot.laser_pose.x
    assert nav.coverage.contains(nav.obstacle_points).all()
    assert not nav.coverage.contains([[-1.0, -1.0]]).any()  # behind-right, outside the paper's ±60°
    # radius unknown: half the visible chord
    nav2 = Observer(oracle(robot, {(0.8, 0.3)})).observe(robot)
    assert nav2.landmarks[0].radius_m == pytest.approx(0.04, abs=0.01)
    # nothing recognised: no scan, no obstacles
    empty = Observer(oracle(robot, set())).observe(robot)
    assert not empty.laser_queried and empty.landmarks == () and empty.obstacle_points.shape == (0, 2)
    assert empty.coverage is None


def test_observer_bad_input_leaves_counters_unchanged():
    robot = CountingRobot(discs=[(0.7, 0.0, 0.05)])
    with pytest.raises(ValueError, match="robot"):
        Observer(lambda img: []).look(object())
    with pytest.raises(ValueError, match="recognise"):
        Observer(None)
    with pytest.raises(ValueError, match="camera"):
        Observer(lambda img: [], camera="left")
    with pytest.raises(ValueError, match="landmark_radius_m"):
        Observer(lambda img: [], landmark_radius_m=0.0)
    with pytest.raises(ValueError, match="laser_params"):
        Observer(lambda img: [], laser_params=FusionParams())
    with pytest.raises(ValueError, match="always_scan"):
        Observer(lambda img: [], always_scan=1)
    observer = Observer(lambda img: [Det(math.nan, 0.1, True)])
    with pytest.raises(ValueError, match="bearing_rad"):
        observer.look(robot)
    assert observer.laser_queries == 0 and robot.scans == 0
    observer2 = Observer(lambda img: 42)
    with pytest.raises(ValueError, match="recognise returned int"):
        observer2.look(robot)
    assert observer2.laser_queries == 0 and robot.scans == 0


def test_navigator_runs_on_the_observer():
    """End to end on the in-memory robot: both landmarks mapped by camera-gated laser ranging.

    The laser window is widened to 2 m: with the paper's 1 m window the far
    landmark (1.6 m) cannot be ranged before the robot walks, and pass-between
    needs both mapped to plan.
    """
    from naoslam.navigator import Navigator, NavigatorParams

    class P:
        def step(self, e):
            return 0.9 * e

        def reset(self):
            pass

    lms = ((0.8, 0.4, 0.05), (1.6, -0.45, 0.05))
    robot = KinematicRobot(discs=lms)
    observer = Observer(oracle(robot, {(x, y) for x, y, _ in lms}), laser_params=LaserParams(range_max_m=2.0),
                        landmark_radius_m=0.05)
    res = Navigator(robot, observer, P(), NavigatorParams(), truth=robot.ground_truth).run()
    assert res.reached_goal, res.stop_reason
    means = np.array([m for m, _ in res.landmarks.values()])
    assert len(means) == 2
    for x, y, _ in lms:
        assert np.min(np.hypot(means[:, 0] - x, means[:, 1] - y)) < 0.02
    assert observer.laser_queries == res.laser_queries < res.looks == observer.images


def test_observer_box_landmarks_report_a_containing_radius():
    robot = CountingRobot(discs=[(0.8, 0.3, 0.05)])
    nav = Observer(oracle(robot, {(0.8, 0.3)}), landmark_radius_m=0.05,
                   laser_params=LaserParams(object_shape="box")).observe(robot)
    assert nav.landmarks[0].radius_m == pytest.approx(0.05 * math.sqrt(2))


@pytest.mark.parametrize("world_name", ["two-landmarks", "landmark-and-distractor"])
def test_emulator_end_to_end_with_the_recogniser(world_name):
    """The paper's scenes in the emulator: camera recogniser, simulated URG-04LX, fusion.

    Every landmark is observed (centre within 1.5 cm: σ = 10 mm range noise on
    10 cm boxes), the white box is an obstacle and never an observation, and
    the parallax-corrected bearings agree to well inside the tolerance.
    """
    from emulator import EmulatedRobot
    from naoslam.vision import LandmarkRecognizer
    from naoslam.world import load_world

    from emulator.robot import EmulatorParams
    from emulator.walking import StepNoise
    from naoslam.navigator import NavigatorParams

    world = load_world(world_name)
    observer = Observer(LandmarkRecognizer().detect, landmark_radius_m=0.05,
                        laser_params=LaserParams(range_max_m=2.0, object_shape="box"))
    observations, obstacles = [], []  # world frame: (centre, residual), obstacle centroids
    with EmulatedRobot(world, seed=0, params=EmulatorParams(noise=StepNoise.zero())) as robot:
        # From the start, then (two-landmarks' left landmark is at +40°) after the navigator's look-around turn.
        turns = (0.0, NavigatorParams().look_around_rad) if world_name == "two-landmarks" else (0.0,)
        for turn in turns:
            robot.walkTo(0.0, 0.0, turn)
            result = observer.look(robot)
            assert result.laser_queried
            pose = robot.ground_truth().pose
            observations += [(pose.transform_points([o.cluster.centre_xy])[0], o.bearing_residual_rad)
                             for o in result.observations]
            obstacles += [pose.transform_points([c.centroid_xy])[0] for c in result.obstacles]
    assert observer.laser_queries == len(turns)
    landmarks = [o for o in world.objects if o.landmark]
    others = [o for o in world.objects if not o.landmark]
    for lm in landmarks:
        err = min(math.hypot(c[0] - lm.position[0], c[1] - lm.position[1]) for c, _ in observations)
        assert err < 0.015
    for _, residual in observations:
        assert abs(residual) < 0.02
    for other in others:
        assert min(math.hypot(c[0] - other.position[0], c[1] - other.position[1]) for c in obstacles) < 0.08
        assert min(math.hypot(c[0] - other.position[0], c[1] - other.position[1]) for c, _ in observations) > 0.2
