import numpy as np
import pytest

from naoslam.plots import covariance_ellipse, plot_trajectory


def test_covariance_ellipse_axes():
    w, h, a = covariance_ellipse(np.diag([4.0, 1.0]), n_sigma=1.0)
    assert (w, h) == pytest.approx((4.0, 2.0))
    assert abs(a) % 180 == pytest.approx(0.0, abs=1e-9)


def test_plot_trajectory_writes_png(tmp_path):
    poses = np.array([[0, 0, 0], [0.2, 0.01, 0.02], [0.4, 0.0, 0.0]])
    covs = np.stack([np.eye(3) * 1e-3 * (i + 1) for i in range(3)])
    out = plot_trajectory(
        tmp_path / "t.png", est_poses=poses, est_covs=covs, reference=[[0, 0], [1.4, 0]],
        laser_points=[[0.8, 0.4], [0.81, 0.41]], landmarks_est={"L0": ([0.85, 0.45], np.eye(2) * 1e-3)},
        landmarks_true=[[0.85, 0.45]], obstacles_true=[[1.0, -0.3]], true_path=poses[:, :2], title="t",
    )
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    # The walks the safety rule shifted are marked.
    marked = plot_trajectory(tmp_path / "s.png", est_poses=poses, shifted=[[0.4, 0.0]])
    plain = plot_trajectory(tmp_path / "p.png", est_poses=poses)
    assert marked.read_bytes() != plain.read_bytes()
