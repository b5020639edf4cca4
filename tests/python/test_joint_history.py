import numpy as np
import pytest

from closerange.joint_history import JointHistory


def test_interpolates_and_holds_ends():
    history = JointHistory(["a", "b"])
    history.add(1.0, ["a", "b"], np.array([0.0, 1.0]))
    history.add(2.0, ["b", "a"], np.array([3.0, 1.0]))
    np.testing.assert_allclose(history.at(1.5), [0.5, 2.0])
    np.testing.assert_allclose(history.at(0.0), [0.0, 1.0])
    np.testing.assert_allclose(history.at(9.0), [1.0, 3.0])


def test_partial_messages_keep_previous_values_and_unknown_is_nan():
    history = JointHistory(["a", "b", "c"])
    history.add(0.0, ["a"], np.array([1.0]))
    history.add(1.0, ["b", "zzz"], np.array([2.0, 5.0]))
    q = history.at(1.0)
    assert q[0] == 1.0 and q[1] == 2.0 and np.isnan(q[2])


def test_rejects_backwards_and_empty():
    history = JointHistory(["a"])
    with pytest.raises(LookupError):
        history.at(0.0)
    history.add(1.0, ["a"], np.array([0.0]))
    with pytest.raises(ValueError, match="earlier"):
        history.add(0.5, ["a"], np.array([0.0]))


def test_forgets_old_samples():
    history = JointHistory(["a"], keep=1.0)
    for k in range(100):
        history.add(0.1 * k, ["a"], np.array([float(k)]))
    assert len(history) <= 12
    np.testing.assert_allclose(history.at(9.85), [98.5])


def test_refuses_a_message_with_a_non_finite_position_whole():
    history = JointHistory(["a", "b"])
    history.add(1.0, ["a", "b"], np.array([0.5, 1.0]))
    with pytest.raises(ValueError, match="joint b position nan is not finite"):
        history.add(2.0, ["a", "b"], np.array([3.0, np.nan]))
    history.add(2.0, ["a", "gripper"], np.array([0.7, np.nan]))  # a joint the robot does not have
    np.testing.assert_allclose(history.at(2.0), [0.7, 1.0])
    assert len(history) == 2


def test_known_stamp_is_the_oldest_joints_newest_value():
    history = JointHistory(["a", "b"])
    history.add(1.0, ["a", "b"], np.array([0.0, 0.0]))
    history.add(2.0, ["a"], np.array([1.0]))
    assert history.latest_stamp() == 2.0 and history.known_stamp() == 1.0
    history.add(3.0, ["b", "a"], np.array([1.0, 2.0]))
    assert history.known_stamp() == 3.0
