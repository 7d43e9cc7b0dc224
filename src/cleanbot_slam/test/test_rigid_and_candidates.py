import numpy as np
from scipy.spatial.transform import Rotation

from cleanbot_slam.candidates import CandidatePolicy, select_candidates
from cleanbot_slam.rigid import estimate_rigid_transform, information_in_local_frame, point_covariances


def _scene(rng, n=300):
    points = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-0.8, 0.8, n), rng.uniform(0.8, 3.0, n)])
    transform = np.eye(4)
    transform[:3, :3] = Rotation.from_euler("xyz", [2, -5, 3], degrees=True).as_matrix()
    transform[:3, 3] = (0.05, -0.02, 0.1)
    return points, transform


def test_ransac_recovers_known_transform_with_40_percent_outliers():
    rng = np.random.default_rng(1)
    source, truth = _scene(rng)
    target = source @ truth[:3, :3].T + truth[:3, 3]
    target += rng.normal(0, 0.002, target.shape)
    outliers = rng.choice(len(source), int(0.4 * len(source)), replace=False)
    target[outliers] += rng.uniform(-0.5, 0.5, (len(outliers), 3))
    cov = point_covariances(source, 525.0)
    estimate = estimate_rigid_transform(source, target, cov, point_covariances(target, 525.0), rng)
    assert estimate is not None
    assert np.allclose(estimate.transform[:3, 3], truth[:3, 3], atol=0.003)
    assert np.degrees(Rotation.from_matrix(estimate.transform[:3, :3].T @ truth[:3, :3]).magnitude()) < 0.2
    found = set(estimate.inliers.tolist())
    assert len(found & set(outliers.tolist())) < 0.02 * len(outliers)
    assert len(found) > 0.9 * (len(source) - len(outliers))
    assert np.all(np.linalg.eigvalsh(estimate.information) > 0)


def test_ransac_gives_up_on_pure_noise():
    rng = np.random.default_rng(2)
    source, _ = _scene(rng, 100)
    target = rng.uniform(-2, 2, source.shape)
    cov = point_covariances(source, 525.0)
    assert estimate_rigid_transform(source, target, cov, cov, rng, min_inliers=15) is None


def test_information_moves_to_the_edge_frame_without_changing_its_spectrum_for_a_pure_rotation():
    transform = np.eye(4)
    transform[:3, :3] = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    information = np.diag([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    moved = information_in_local_frame(transform, information)
    assert np.allclose(np.linalg.eigvalsh(moved), np.linalg.eigvalsh(information))
    assert np.allclose(moved, moved.T)


def test_candidates_are_predecessors_then_geodesic_then_random_and_all_earlier():
    rng = np.random.default_rng(0)
    neighbours = {i: {i - 1, i + 1} for i in range(1, 40)}
    neighbours[39].add(2)   # a loop closure: frame 2 is near frame 39 in the graph
    neighbours[2] = {1, 3, 39}
    policy = CandidatePolicy(predecessors=8, geodesic=2, random=3, geodesic_depth=2)
    chosen = select_candidates(40, neighbours, policy, rng)
    assert chosen[:8] == list(range(39, 31, -1))
    assert len(chosen) == len(set(chosen)) == 13 and all(c < 40 for c in chosen)
    assert set(chosen[8:10]) <= {1, 2, 3}   # reached through the loop closure within two hops
    assert select_candidates(0, {}, policy, rng) == []
    assert select_candidates(3, {0: {1}, 1: {0, 2}, 2: {1}}, policy, rng) == [2, 1, 0]


def test_mahalanobis_refinement_beats_the_closed_form_when_depth_noise_dominates():
    from cleanbot_slam.rigid import align_rigid, refine_mahalanobis
    rng = np.random.default_rng(3)
    closed_errors, refined_errors = [], []
    for _ in range(20):
        source, truth = _scene(rng, 150)
        target = source @ truth[:3, :3].T + truth[:3, 3]
        cov_source, cov_target = point_covariances(source, 525.0), point_covariances(target, 525.0)
        # noise drawn from the covariances themselves: along z several times larger than across at 2-3 m
        source = source + rng.normal(size=source.shape) * np.sqrt(np.diagonal(cov_source, axis1=1, axis2=2))
        target = target + rng.normal(size=target.shape) * np.sqrt(np.diagonal(cov_target, axis1=1, axis2=2))
        rotation, translation = align_rigid(source, target)
        closed_errors.append(np.linalg.norm(translation - truth[:3, 3]))
        rotation, translation = refine_mahalanobis(rotation, translation, source, target, cov_source, cov_target)
        refined_errors.append(np.linalg.norm(translation - truth[:3, 3]))
    assert np.mean(refined_errors) < 0.8 * np.mean(closed_errors)


def test_matcher_finds_the_same_true_pairs_again_from_its_kept_index():
    from cleanbot_slam.features import Features, Matcher
    rng = np.random.default_rng(4)
    train = rng.integers(0, 256, (300, 32), dtype=np.uint8)
    query = train.copy()
    query[:, 0] ^= 1  # one flipped bit: every query's nearest is its own row
    new, old = (
        Features(np.zeros((300, 2), np.float32), query, True),
        Features(np.zeros((300, 2), np.float32), train, True),
    )
    matcher = Matcher(True, 0.8)
    first, second = matcher.match(new, old), matcher.match(new, old)
    assert np.array_equal(first, second)
    assert len(first) > 250 and np.all(first[:, 0] == first[:, 1])
