"""The objective evaluation's measures against independent routes: the Fréchet distance against
scipy's sqrtm and the 1-D closed form, the canonical correlation against sklearn's CCA, the
per-clip sums against brute-force recomputation on repeated clips, and GENEA's measures telling
apart what one mean acceleration cannot."""

import numpy as np
import pytest
from scipy import linalg

from model.evaluation.numerical import (FrechetError, Moments, canonical_correlation, clip_statistics,
                                        frechet_distance, frechet_from_moments, hellinger, histogram, measures)

FPS = 12.0


def sqrtm_route(a, b):
    """The FID code's route (pytorch-fid): sqrtm of the product, its real part."""
    mu = a.mean(0) - b.mean(0)
    ca, cb = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    return float(mu @ mu + np.trace(ca + cb - 2 * linalg.sqrtm(ca @ cb).real))


def test_the_frechet_distance_equals_the_sqrtm_route_and_the_closed_form():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(400, 6)) @ rng.normal(size=(6, 6))
    b = rng.normal(1.0, 1.0, size=(300, 6)) @ rng.normal(size=(6, 6))
    assert frechet_distance(a, b) == pytest.approx(sqrtm_route(a, b), rel=1e-9)
    # one dimension: (mu_a - mu_b)^2 + (sd_a - sd_b)^2
    x, y = rng.normal(0, 1, (500, 1)), rng.normal(2, 3, (500, 1))
    expected = (x.mean() - y.mean()) ** 2 + (x.std(ddof=1) - y.std(ddof=1)) ** 2
    assert frechet_distance(x, y) == pytest.approx(expected, rel=1e-12)
    assert frechet_distance(a, a) == 0.0
    # a singular covariance (a constant feature) is no error: its square root is still real
    assert frechet_distance(np.c_[a, np.zeros(len(a))], np.c_[a, np.zeros(len(a))]) == 0.0


def test_a_matrix_that_is_no_covariance_is_an_error_not_a_clipped_zero():
    bad = np.diag([1.0, -0.5])
    with pytest.raises(FrechetError, match="a covariance has eigenvalue -0.5: not a covariance"):
        frechet_from_moments(np.zeros(2), bad, np.zeros(2), np.eye(2))
    with pytest.raises(FrechetError, match="A\\^1/2 B A\\^1/2 has eigenvalue -0.5"):
        frechet_from_moments(np.zeros(2), np.eye(2), np.zeros(2), bad)


def test_ground_truths_kept_square_root_follows_its_weights():
    """weighted_frechet keeps ground truth's square root for the last weighting asked: alternating
    weightings (and methods) give what the distance of the two weighted Gaussians gives afresh."""
    from model.evaluation.numerical import Moments, weighted_frechet

    rng = np.random.default_rng(4)
    truth = Moments.of([rng.normal(size=(30, 3)) for _ in range(6)], 3)
    methods = [Moments.of([rng.normal(scale=s, size=(25, 3)) for _ in range(6)], 3) for s in (0.5, 2.0)]
    weightings = [np.ones(6), rng.multinomial(6, np.full(6, 1 / 6)).astype(float), np.ones(6)]
    for tw in weightings:
        for method in methods:
            for w in (tw, weightings[1]):
                expected = frechet_from_moments(*truth.gaussian(tw), *method.gaussian(w))
                assert weighted_frechet(truth, tw, method, w) == pytest.approx(expected, rel=1e-12)
    assert weighted_frechet(truth, np.ones(6), truth, np.ones(6)) == 0.0


def test_the_canonical_correlation_is_sklearns_first_component():
    from scipy.stats import pearsonr
    from sklearn.cross_decomposition import CCA

    rng = np.random.default_rng(1)
    latent = rng.normal(size=(2000, 1))
    x = latent @ rng.normal(size=(1, 5)) + rng.normal(size=(2000, 5))
    y = latent @ rng.normal(size=(1, 4)) + 1.5 * rng.normal(size=(2000, 4))
    y = np.c_[y, np.full(2000, 3.0)]  # a constant column, left out as GENEA's code leaves it out
    u, v = CCA(n_components=1, max_iter=1500, tol=1e-12).fit(x, y[:, :4]).transform(x, y[:, :4])
    theirs = pearsonr(u[:, 0], v[:, 0])[0]
    moments = Moments.of([np.c_[x, y]], 10)
    # y has 5 columns, x 5: the first 5 are x
    ours = canonical_correlation(moments, np.ones(1), 5)
    assert ours == pytest.approx(theirs, abs=1e-6)


def test_hellinger_and_the_overflow_bin():
    assert hellinger(np.array([1.0, 2, 3]), np.array([2.0, 4, 6])) == 0.0
    assert hellinger(np.array([1.0, 0]), np.array([0.0, 1])) == pytest.approx(1.0)
    p, q = np.array([0.5, 0.5]), np.array([0.9, 0.1])
    assert hellinger(p, q) == pytest.approx(np.sqrt(1 - np.sqrt(0.45) - np.sqrt(0.05)), rel=1e-12)
    counts = histogram(np.array([0.0, 0.05, 0.15, 5.0, 99.0]), 0.1, 1.0)
    assert len(counts) == 11 and counts[0] == 2 and counts[1] == 1 and counts[-1] == 2  # 5 and 99 above the top


def moving(rng, clips=5, frames=80):
    """Smooth motion of the 8 joints (sinusoids of random phase), (T, 8, 2) per clip."""
    t = np.arange(frames)[:, None, None] / FPS
    return [np.sin(2 * np.pi * 0.8 * t + rng.uniform(0, 6, (1, 8, 2))) * rng.uniform(0.05, 0.3, (1, 8, 2))
            for _ in range(clips)]


def test_weights_are_resamples_each_clip_counted_as_often_as_drawn():
    rng = np.random.default_rng(2)
    truth, method = moving(rng), moving(rng)
    weights = np.array([2.0, 0, 1, 3, 1])
    repeated = [c for c, w in zip(method, weights) for _ in range(int(w))]
    repeated_truth = [c for c, w in zip(truth, weights) for _ in range(int(w))]
    ours = measures(clip_statistics(method, FPS, truth), clip_statistics(truth, FPS), weights)
    brute = measures(clip_statistics(repeated, FPS, repeated_truth), clip_statistics(repeated_truth, FPS),
                     np.ones(len(repeated)))
    for key, value in ours.items():
        np.testing.assert_allclose(value, brute[key], rtol=1e-7, atol=1e-12, err_msg=key)
    # brute force: each joint's mean acceleration by loops, then its mean over the clips drawn
    loops = np.mean([[np.mean([np.linalg.norm(c[f + 2, j] - 2 * c[f + 1, j] + c[f, j]) * FPS ** 2
                               for f in range(len(c) - 2)]) for j in range(8)] for c in repeated], axis=0)
    assert ours["acceleration"] == pytest.approx(loops.mean(), rel=1e-12)


def test_a_still_pose_with_noise_passes_the_mean_acceleration_but_not_genea_measures():
    """The figure that fooled the old table: a still pose plus white noise scaled to people's mean
    acceleration has accel/GT 1.00; its jerk, speed histogram, step FD and canonical correlation
    say what it is."""
    rng = np.random.default_rng(3)
    truth = moving(rng, clips=40, frames=120)  # ~900 step windows: enough for their 80-number FD
    truth_stats = clip_statistics(truth, FPS)
    noise = [c.mean(axis=0) + rng.normal(0, 1, c.shape) for c in truth]
    scale = measures(clip_statistics(noise, FPS, truth), truth_stats, np.ones(40))["acceleration_ratio"]
    noise = [c.mean(axis=0) + (n - c.mean(axis=0)) / scale for c, n in zip(truth, noise)]
    fake = measures(clip_statistics(noise, FPS, truth), truth_stats, np.ones(40))
    played_backwards = [c[::-1] for c in truth]  # people's motion, its speeds and steps' spread kept
    real = measures(clip_statistics(played_backwards, FPS, truth), truth_stats, np.ones(40))
    assert fake["acceleration_ratio"] == pytest.approx(1.0, abs=1e-9)
    assert fake["jerk_ratio"] > 1.5 and real["jerk_ratio"] < 1.3
    assert fake["speed_hellinger"] > 3 * real["speed_hellinger"]
    assert fake["step_fd"] > 3 * real["step_fd"]
    assert fake["cca"] < 0.2 < 0.5 < real["cca"]


def test_moments_of_weighted_clips_are_the_stacked_rows_mean_and_covariance():
    rng = np.random.default_rng(4)
    clips = [rng.normal(size=(n, 3)) for n in (5, 9, 4)]
    weights = np.array([1.0, 2, 3])
    stacked = np.concatenate([c for c, w in zip(clips, weights) for _ in range(int(w))])
    mean, cov = Moments.of(clips, 3).gaussian(weights)
    np.testing.assert_allclose(mean, stacked.mean(0), rtol=1e-12)
    np.testing.assert_allclose(cov, np.cov(stacked, rowvar=False), rtol=1e-10)
