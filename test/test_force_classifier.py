"""Force classification: drop rule, reward comparison, majority vote, baseline rule."""

import numpy as np
import pytest
import torch

from mixadv_ros.learning.force_classifier import (
    AlwaysAdversarial,
    ForceClassification,
    ForceLabel,
    VotingForceClassifier,
    classify_force,
    reward_predictor,
)
from mixadv_ros.learning.grasp_net import GraspNet
from mixadv_ros.learning.policy import Grasp, GraspPolicy, GraspPose

BEFORE = np.full((64, 64, 3), 100, dtype=np.uint8)
AFTER = np.full((64, 64, 3), 160, dtype=np.uint8)
HELD = GraspPose(32.0, 30.0, 0.5)


def _brightness_predictor(image, u, v, theta):
    """Predicted reward grows with image brightness, the same at every grasp."""
    return np.full(len(u), image.mean() / 255.0)


def _split_predictor(higher_after: int):
    """In s++ the first ``higher_after`` samples predict more than in s+, the rest less."""

    def predict(image, u, v, theta):
        if image is BEFORE:
            return np.zeros(len(u))
        rewards = np.full(len(u), -0.5)
        rewards[:higher_after] = 0.5
        return rewards

    return predict


def _never_called(image, u, v, theta):
    raise AssertionError("a dropped object needs no prediction")


def test_drop_is_adversarial_without_prediction() -> None:
    result = classify_force(
        BEFORE, AFTER, HELD, HELD, _never_called, dropped=True, rng=np.random.default_rng(0)
    )
    assert result == ForceClassification(ForceLabel.ADVERSARIAL, True, 0, 0, None, None)


def test_force_that_raises_predicted_reward_is_collaborative() -> None:
    result = classify_force(
        BEFORE, AFTER, HELD, HELD, _brightness_predictor, False, np.random.default_rng(0)
    )
    assert result.label is ForceLabel.COLLABORATIVE
    assert (result.votes_collaborative, result.votes_adversarial) == (17, 0)
    assert result.mean_predicted_after > result.mean_predicted_before


def test_force_that_lowers_predicted_reward_is_adversarial() -> None:
    result = classify_force(
        AFTER, BEFORE, HELD, HELD, _brightness_predictor, False, np.random.default_rng(0)
    )
    assert result.label is ForceLabel.ADVERSARIAL
    assert (result.votes_collaborative, result.votes_adversarial) == (0, 17)


def test_unchanged_prediction_counts_as_collaborative() -> None:
    # R(s++) >= R(s+) is collaborative (A^Col includes equality).
    result = classify_force(
        BEFORE, BEFORE.copy(), HELD, HELD, _brightness_predictor, False, np.random.default_rng(0)
    )
    assert result.label is ForceLabel.COLLABORATIVE


@pytest.mark.parametrize(
    ("higher_after", "label"),
    [(10, ForceLabel.COLLABORATIVE), (9, ForceLabel.COLLABORATIVE), (8, ForceLabel.ADVERSARIAL)],
)
def test_vote_follows_the_majority(higher_after: int, label: ForceLabel) -> None:
    result = classify_force(
        BEFORE, AFTER, HELD, HELD, _split_predictor(higher_after), False, np.random.default_rng(0)
    )
    assert result.label is label
    assert (result.votes_collaborative, result.votes_adversarial) == (
        higher_after,
        17 - higher_after,
    )


def test_tie_is_adversarial() -> None:
    result = classify_force(
        BEFORE,
        AFTER,
        HELD,
        HELD,
        _split_predictor(8),
        False,
        np.random.default_rng(0),
        num_samples=16,
    )
    assert (result.votes_collaborative, result.label) == (8, ForceLabel.ADVERSARIAL)


def test_same_noise_draw_before_and_after() -> None:
    calls = []

    def recorder(image, u, v, theta):
        calls.append(np.stack([u, v, theta], axis=1))
        return np.zeros(len(u))

    table = np.zeros((400, 400, 3), dtype=np.uint8)  # large enough that nothing is clipped
    held = GraspPose(200.0, 190.0, 0.5)
    moved = GraspPose(held.u + 2.0, held.v - 1.0, held.theta)
    classify_force(
        table, table, held, moved, recorder, False, np.random.default_rng(0), num_samples=2001
    )
    before, after = calls
    np.testing.assert_allclose(after - before, np.broadcast_to([2.0, -1.0, 0.0], before.shape))
    # Sigma: 9 px on each centre axis, theta kept (the paper perturbs the position only).
    assert np.std(before[:, 0]) == pytest.approx(9.0, rel=0.1)
    assert np.std(before[:, 1]) == pytest.approx(9.0, rel=0.1)
    np.testing.assert_array_equal(before[:, 2], held.theta)


def test_samples_off_the_image_are_clipped_to_it() -> None:
    seen = []

    def recorder(image, u, v, theta):
        seen.append((u.min(), u.max(), v.min(), v.max()))
        return np.zeros(len(u))

    classify_force(
        BEFORE,
        AFTER,
        (0.0, 63.0, 0.0),
        (0.0, 63.0, 0.0),
        recorder,
        False,
        np.random.default_rng(0),
        sigma_px=30.0,
    )
    for u_min, u_max, v_min, v_max in seen:
        assert u_min >= 0.0 and u_max <= 63.0 and v_min >= 0.0 and v_max <= 63.0


def test_classifier_refuses_bad_input() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="num_samples"):
        classify_force(BEFORE, AFTER, HELD, HELD, _brightness_predictor, False, rng, num_samples=0)
    with pytest.raises(ValueError, match="sigma_px"):
        classify_force(BEFORE, AFTER, HELD, HELD, _brightness_predictor, False, rng, sigma_px=-1.0)
    with pytest.raises(ValueError, match="held_before"):
        classify_force(BEFORE, AFTER, (1.0, 2.0), HELD, _brightness_predictor, False, rng)
    with pytest.raises(ValueError, match="image_after"):
        classify_force(BEFORE, AFTER[..., 0], HELD, HELD, _brightness_predictor, False, rng)
    with pytest.raises(ValueError, match="17 finite rewards"):
        classify_force(BEFORE, AFTER, HELD, HELD, lambda *a: np.zeros(3), False, rng)
    with pytest.raises(ValueError, match="dropped must be a bool"):
        classify_force(BEFORE, AFTER, HELD, HELD, _brightness_predictor, None, rng)


def test_voting_classifier_and_baseline_share_the_interface() -> None:
    voting = VotingForceClassifier(_brightness_predictor)
    baseline = AlwaysAdversarial()
    arguments = (BEFORE, AFTER, HELD, HELD, False, np.random.default_rng(0))
    assert voting(*arguments).label is ForceLabel.COLLABORATIVE
    assert baseline(*arguments) == ForceClassification(
        ForceLabel.ADVERSARIAL, False, 0, 0, None, None
    )
    dropped = baseline(BEFORE, AFTER, HELD, HELD, True, np.random.default_rng(0))
    assert dropped.label is ForceLabel.ADVERSARIAL and dropped.dropped
    with pytest.raises(ValueError, match="num_samples"):
        VotingForceClassifier(_brightness_predictor, num_samples=-3)


def test_cnn_adapter_predicts_like_the_policy() -> None:
    torch.manual_seed(0)
    net = GraspNet()
    policy = GraspPolicy(net)
    image = np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    u, v, theta = np.array([10.0, 40.0]), np.array([20.0, 50.0]), np.array([0.0, 1.0])
    from_net = reward_predictor(net)(image, u, v, theta)
    np.testing.assert_array_equal(from_net, reward_predictor(policy)(image, u, v, theta))
    assert from_net[1] == pytest.approx(policy.predict_reward(image, (40.0, 50.0, 1.0)))
    result = VotingForceClassifier(reward_predictor(net))(
        image, image[::-1].copy(), HELD, HELD, False, np.random.default_rng(0)
    )
    assert result.votes_collaborative + result.votes_adversarial == 17
    with pytest.raises(TypeError, match="GraspNet or GraspPolicy"):
        reward_predictor(object())


def test_held_configuration_may_be_a_policy_grasp() -> None:
    grasp = Grasp(u=32.0, v=30.0, theta=0.5, angle_index=3, probability=0.7, explored=False)
    result = classify_force(
        BEFORE, AFTER, grasp, grasp, _brightness_predictor, False, np.random.default_rng(0)
    )
    assert result.label is ForceLabel.COLLABORATIVE


def test_tolerance_forgives_a_fall_within_the_noise_only():
    from mixadv_ros.learning.force_classifier import classify_force

    def falling_by(amount):
        def predict(image, u, v, theta):
            return np.full(len(u), 0.5 - (amount if image[0, 0, 0] == 160 else 0.0))
        return predict

    rng = np.random.default_rng(0)
    small = classify_force(BEFORE, AFTER, HELD, HELD, falling_by(0.01), False, rng,
                           tolerance=0.02)
    assert small.label is ForceLabel.COLLABORATIVE
    large = classify_force(BEFORE, AFTER, HELD, HELD, falling_by(0.05), False, rng,
                           tolerance=0.02)
    assert large.label is ForceLabel.ADVERSARIAL
    printed = classify_force(BEFORE, AFTER, HELD, HELD, falling_by(0.01), False, rng)
    assert printed.label is ForceLabel.ADVERSARIAL  # R(s++) >= R(s+) as printed
    with pytest.raises(ValueError, match="not both"):
        classify_force(BEFORE, AFTER, HELD, HELD, falling_by(0.0), False, rng,
                       min_gain=0.0, tolerance=0.1)


def test_rescale_lifted_shrinks_about_the_image_centre_and_moves_the_grasp_with_it():
    from mixadv_ros.learning.force_classifier import rescale_lifted

    image = np.zeros((101, 101, 3), np.uint8)
    image[50, 80] = 255  # 30 px right of the centre (50, 50)
    small, held = rescale_lifted(image, np.array([80.0, 50.0, 0.3]), 1.5)
    assert held == pytest.approx([70.0, 50.0, 0.3])
    assert np.unravel_index(np.argmax(small[:, :, 0]), small.shape[:2]) == (50, 70)
    with pytest.raises(ValueError, match="magnification"):
        rescale_lifted(image, held, 0.0)


# ------------------------------------------------------------ the table-view vote
TABLE_RGB = (160, 250, 160)
SIZE = 161


def _scene(centre, angle_rad, scale=1.0):
    """A T-shaped object (so that its pose is unique) of colour red on the table colour:
    the bar of the T along ``angle_rad`` (image axes), its corner points scaled by
    ``scale`` about the image centre."""
    import cv2

    image = np.empty((SIZE, SIZE, 3), np.uint8)
    image[:] = TABLE_RGB
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    mid = (SIZE - 1) / 2.0

    def place(points):
        points = np.asarray(points, float)
        world = centre + points @ np.array([[c, s], [-s, c]])
        return np.round((mid + (world - mid) * scale) * 16).astype(np.int32)

    cv2.fillPoly(image, [place([[-30, -5], [30, -5], [30, 5], [-30, 5]])], (220, 30, 30),
                 cv2.LINE_AA, shift=4)
    cv2.fillPoly(image, [place([[-5, 5], [5, 5], [5, 30], [-5, 30]])], (220, 30, 30),
                 cv2.LINE_AA, shift=4)
    return image


def test_register_object_recovers_a_rigid_motion_of_the_object():
    from mixadv_ros.learning.force_classifier import register_object

    reference = _scene(np.array([80.0, 75.0]), 0.2)
    moved = _scene(np.array([88.0, 70.0]), 0.2 + np.radians(12))
    warp = register_object(reference, moved)
    # The moved object's centre and a point on its arm go back to the reference's.
    def at(local, centre, angle):
        c, s = np.cos(angle), np.sin(angle)
        return centre + np.array(local) @ np.array([[c, s], [-s, c]])

    for local in ((0.0, 0.0), (25.0, 0.0), (0.0, 25.0)):
        back = warp @ np.append(at(local, np.array([88.0, 70.0]), 0.2 + np.radians(12)), 1.0)
        assert back == pytest.approx(at(local, np.array([80.0, 75.0]), 0.2), abs=0.7)
    assert np.degrees(np.arctan2(warp[1, 0], warp[0, 0])) == pytest.approx(-12, abs=0.5)


def test_register_object_refuses_a_view_without_an_object():
    from mixadv_ros.learning.force_classifier import register_object

    empty = np.empty((SIZE, SIZE, 3), np.uint8)
    empty[:] = TABLE_RGB
    with pytest.raises(ValueError, match="no object"):
        register_object(_scene(np.array([80.0, 80.0]), 0.0), empty)


def test_table_configurations_carry_the_held_grasp_with_the_object_onto_the_table():
    """s: the object on the table; s+: lifted (1.25x larger about the centre), unmoved in
    the hand; s++: the object slid 10 px along its bar and turned 8 degrees in the fixed
    hand. The table grasps are where the hand sits on the object in each view."""
    from mixadv_ros.learning.force_classifier import table_configurations

    m = 1.25
    centre = np.array([80.0, 80.0])
    table = _scene(centre, 0.0)
    lifted = _scene(centre, 0.0, m)
    hand = np.array([95.0, 80.0])  # on the bar, 15 px right of the centre (table scale)
    held = GraspPose(80 + 15 * m, 80.0, 1.0)  # the hand's pixel in the lifted views
    turn = np.radians(8)
    # In s++ the object's centre moved so that the hand now sits 5 px right of it, the bar
    # turned by 8 degrees about the hand.
    c, s = np.cos(turn), np.sin(turn)
    moved_centre = hand - np.array([5.0, 0.0]) @ np.array([[c, s], [-s, c]])
    after = _scene(moved_centre, turn, m)
    before_on_table, after_on_table = table_configurations(table, lifted, after, held, held, m)
    assert (before_on_table.u, before_on_table.v) == pytest.approx(tuple(hand), abs=0.7)
    assert before_on_table.theta == pytest.approx(1.0, abs=0.01)
    assert (after_on_table.u, after_on_table.v) == pytest.approx((85.0, 80.0), abs=0.8)
    # The object turned by +8 degrees under the hand: relative to it, the hand by -8
    # (image angles; the grasp angle is a world yaw, whose sense the image flips).
    assert after_on_table.theta - before_on_table.theta == pytest.approx(turn, abs=0.01)


def test_table_view_vote_asks_the_cnn_on_s_where_the_object_is_held():
    """The predictor scores only the table image s, higher nearer the object's centre: a
    force that slid the hand's place on the object towards the centre is collaborative,
    one that slid it away adversarial; the lifted views are never scored."""
    m = 1.25
    centre = np.array([80.0, 80.0])
    table = _scene(centre, 0.0)
    lifted = _scene(centre, 0.0, m)
    held = GraspPose(80 + 15 * m, 80.0, 0.0)

    def predict(image, u, v, theta):
        assert image is table, "the table view scores s only"
        return 1.0 - np.hypot(u - centre[0], v - centre[1]) / 100.0

    def vote(offset_after):
        moved_centre = np.array([held.u / m + (80 - 80 / m) - offset_after, 80.0])
        after = _scene(moved_centre, 0.0, m)
        return classify_force(lifted, after, held, held, predict, False,
                              np.random.default_rng(0), sigma_px=2.0, view="table",
                              image_table=table, magnification=m)

    assert vote(5.0).label is ForceLabel.COLLABORATIVE  # the hand now 5 px from the centre
    assert vote(25.0).label is ForceLabel.ADVERSARIAL  # 25 px, on the bar's end
    with pytest.raises(ValueError, match="image_table"):
        classify_force(lifted, lifted, held, held, predict, False, np.random.default_rng(0),
                       view="table", magnification=m)
    with pytest.raises(ValueError, match="view"):
        classify_force(lifted, lifted, held, held, predict, False, np.random.default_rng(0),
                       view="side")
    voting = VotingForceClassifier(predict, sigma_px=2.0, view="table", magnification=m)
    with pytest.raises(ValueError, match="image_table"):
        voting(lifted, lifted, held, held, False, np.random.default_rng(0))
    assert voting(lifted, _scene(np.array([94.0, 80.0]), 0.0, m), held, held, False,
                  np.random.default_rng(0), image_table=table).label is ForceLabel.COLLABORATIVE
