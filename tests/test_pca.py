import numpy as np
import pytest
from PIL import Image

from model.pca import PosePCA
from model.figures import save_figure
from model.figures.pca_poses import pca_figure


def correlated_poses(n=400, seed=0):
    rng = np.random.default_rng(seed)
    latent = rng.normal(size=(n, 4)) * np.array([2.0, 1.0, 0.5, 0.1])
    mixing = rng.normal(size=(4, 16))
    return (latent @ mixing + 0.01 * rng.normal(size=(n, 16)) + 3.0).reshape(n, 8, 2)


def test_matches_the_eigendecomposition_of_the_covariance():
    poses = correlated_poses()
    pca = PosePCA(n_components=6, clip={}).fit(poses)
    x = poses.reshape(len(poses), -1)
    eigval, eigvec = np.linalg.eigh(np.cov(x, rowvar=False))
    order = np.argsort(eigval)[::-1]
    eigval, eigvec = eigval[order], eigvec[:, order]
    np.testing.assert_allclose(pca.explained_variance, eigval[:6], rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(pca.explained_variance_ratio, eigval[:6] / eigval.sum(), rtol=1e-8)
    for k in range(4):  # the well-separated components agree up to sign
        assert abs(abs(pca.components[k] @ eigvec[:, k]) - 1) < 1e-6


def test_agrees_with_scikit_learn():
    from sklearn.decomposition import PCA

    poses = correlated_poses(seed=3)
    ours = PosePCA(n_components=4, clip={}).fit(poses)
    ref = PCA(n_components=4).fit(poses.reshape(len(poses), -1))
    np.testing.assert_allclose(ours.explained_variance_ratio, ref.explained_variance_ratio_, rtol=1e-6)
    z_ours = ours.transform(poses)
    z_ref = ref.transform(poses.reshape(len(poses), -1))
    np.testing.assert_allclose(np.abs(z_ours), np.abs(z_ref), atol=1e-4)


def test_round_trip_and_paper_clipping():
    poses = correlated_poses()
    full = PosePCA(n_components=16, clip={}).fit(poses)
    np.testing.assert_allclose(full.inverse_transform(full.transform(poses)), poses, atol=1e-4)
    paper = PosePCA(n_components=10).fit(poses)  # components 1 and 4 clipped to (-1, 1)
    z, raw = paper.transform(poses), paper.transform(poses, clip=False)
    assert np.abs(raw[:, 0]).max() > 1 and np.abs(z[:, [0, 3]]).max() <= 1.0
    np.testing.assert_array_equal(z[:, [1, 2, 4]], raw[:, [1, 2, 4]])
    assert z.shape == (400, 10) and paper.transform(poses[:5].reshape(1, 5, 8, 2)).shape == (1, 5, 10)


def test_one_dimensional_data_is_one_component():
    t = np.linspace(-1, 1, 50)
    poses = np.zeros((50, 8, 2))
    poses[:, 4, 0] = t  # only the right wrist's x moves
    pca = PosePCA(n_components=2, clip={}).fit(poses)
    assert pca.explained_variance_ratio[0] == pytest.approx(1.0)
    np.testing.assert_allclose(np.abs(pca.components[0].reshape(8, 2)[4, 0]), 1.0)


def test_state_dict_round_trip_and_unfitted_error():
    pca = PosePCA().fit(correlated_poses())
    again = PosePCA.from_state_dict(pca.state_dict())
    poses = correlated_poses(seed=5)
    np.testing.assert_array_equal(again.transform(poses), pca.transform(poses))
    with pytest.raises(ValueError, match="not fitted"):
        PosePCA().transform(poses)


def test_pca_figure_renders_sticks_in_both_side_colours(tmp_path):
    from tests_helpers import colour_share

    pca = PosePCA().fit(correlated_poses())
    png, pdf = save_figure(pca_figure(pca), tmp_path / "fig3")
    assert pdf.read_bytes().startswith(b"%PDF")
    image = np.asarray(Image.open(png).convert("RGB"))
    assert colour_share(image, (214, 39, 40)) > 0.001  # right side, red
    assert colour_share(image, (31, 119, 180)) > 0.001  # left side, blue


def test_pca_figure_draws_on_a_given_axis():
    from matplotlib.figure import Figure

    rng = np.random.default_rng(0)
    pca = PosePCA(4).fit(rng.normal(size=(200, 8, 2)))
    host = Figure()
    left, right = host.subplots(1, 2)
    assert pca_figure(pca, sigmas=(-1, 0, 1), ax=left) is host
    # 7 bones and a head per stick: 4 components x 3 values + the mean pose
    assert len(left.lines) == 8 * (4 * 3 + 1) and not right.lines
