"""Monte Carlo consistency of the EKF-SLAM, after Bailey et al., "Consistency of the EKF-SLAM
algorithm", IROS 2006: the average pose NEES over independent runs must stay inside the
two-sided 95 % chi-square bounds."""
from __future__ import annotations

import math

import numpy as np
from scipy.stats import chi2

from naoslam.robot import wrap_angle
from naoslam.slam import EkfSlam, motion_model, observation_model

RUNS = 50
STEPS = 100
SEED = 2006
#: Commanded step: 0.1 m forward and 3° left, a circle of radius 1.9 m.
U = np.array([0.1, 0.0, math.radians(3.0)])
Q = np.diag([0.01**2, 0.005**2, math.radians(0.5) ** 2])
R = np.diag([0.05**2, math.radians(1.0) ** 2])
P0 = np.diag([0.01**2, 0.01**2, math.radians(0.5) ** 2])
X0 = np.array([0.0, -1.9, 0.0])
MAX_RANGE_M = 4.0
FOV_RAD = math.pi / 2


def landmarks():
    rng = np.random.default_rng(1234)
    return rng.uniform(-4.0, 4.0, size=(15, 2))


def one_run(seed: int, lms: np.ndarray) -> np.ndarray:
    rng = np.random.default_rng(seed)
    # P0, Q and R are diagonal: draw all the noise of the run at once.
    truth = X0 + rng.normal(0.0, np.sqrt(np.diag(P0)))
    odo_noise = rng.normal(0.0, np.sqrt(np.diag(Q)), size=(STEPS, 3))
    meas_noise = rng.normal(0.0, np.sqrt(np.diag(R)), size=(STEPS, len(lms), 2))
    f = EkfSlam(X0, P0)
    nees = np.empty(STEPS)
    for k in range(STEPS):
        truth = motion_model(truth, U)
        f.predict(U + odo_noise[k], Q)
        for j, lm in enumerate(lms):
            r, b = observation_model(truth, lm)
            if not 0.3 < r < MAX_RANGE_M or abs(b) > FOV_RAD:
                continue
            v = meas_noise[k, j]
            f.update(j, r + v[0], wrap_angle(b + v[1]), R)
        nees[k] = f.nees(truth)
    return nees


def test_average_pose_nees_stays_inside_the_95_percent_bounds():
    # The fraction of steps inside the bounds is itself random, and strongly
    # correlated in time (map errors persist), so even a consistent filter
    # misses 90 % for some sets of 50 runs. Measured over 40 independent sets:
    # this filter's fraction has median 0.985, 5th percentile 0.85, and 3 sets
    # under 0.90 (mean NEES 3.04 for 3 dof); an exactly consistent linear
    # Kalman filter on the same geometry (heading known, landmarks seen as
    # relative positions) has median 0.985, 5th percentile 0.76, and 6 sets
    # under 0.90. The spread is the test's, not the filter's: the seeds are
    # pinned, so the check is exact.
    lms = landmarks()
    nees = np.array([one_run(seed, lms) for seed in range(SEED, SEED + RUNS)])
    anees = nees.mean(axis=0)
    lo, hi = chi2.ppf([0.025, 0.975], 3 * RUNS) / RUNS
    inside = (anees >= lo) & (anees <= hi)
    assert inside[:STEPS].mean() >= 0.90, (lo, hi, np.round(anees, 2))
    # And the filter is not merely pessimistic: the overall mean is near 3.
    assert 2.0 < anees.mean() < 4.0


def test_an_overconfident_filter_fails_the_same_check():
    # The check has teeth: pretending the odometry is 10x better than it is
    # drives the average NEES far above the upper bound.
    lms = landmarks()
    runs = []
    for seed in range(10):
        rng = np.random.default_rng(10_000 + seed)
        truth = X0.copy()
        f = EkfSlam(X0, P0)
        out = []
        for _ in range(30):
            truth = motion_model(truth, U)
            f.predict(U + rng.normal(0.0, np.sqrt(np.diag(Q))), Q / 100.0)
            out.append(f.nees(truth))
        runs.append(out)
    hi = chi2.ppf(0.975, 3 * 10) / 10
    assert np.mean(np.array(runs).mean(axis=0) > hi) > 0.5
