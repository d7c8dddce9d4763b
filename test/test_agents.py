"""The second agents: the paper's random one and the scripted roles."""

import numpy as np
import pytest

from mixadv_ros.cell import Direction
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.learning.agents import (
    AdversarialAgent,
    CollaborativeAgent,
    Intent,
    MixedAgent,
    RandomAgent,
    make_agent,
)

FORCES = ForceRange(base=2.0, low=1.0, high=3.0)  # 2 .. 6 N


def test_random_agent_draws_all_directions_within_the_range():
    rng = np.random.default_rng(0)
    forces = [RandomAgent(FORCES).act(rng, None, 1.0) for _ in range(400)]
    assert {f.direction for f in forces} == set(Direction)
    magnitudes = np.array([f.magnitude for f in forces])
    assert magnitudes.min() >= 2.0 and magnitudes.max() <= 6.0
    assert all(f.intent is Intent.UNKNOWN for f in forces)
    scaled = RandomAgent(FORCES).act(rng, None, 2.0)
    assert 4.0 <= scaled.magnitude <= 12.0


def test_adversarial_agent_twists_and_collaborative_agent_aligns():
    rng = np.random.default_rng(1)
    arm = np.array([0.08, 0.01])  # centre of mass 8 cm to the right of the grasp
    adversarial = AdversarialAgent(FORCES).act(rng, arm, 1.0)
    assert adversarial.direction in (Direction.INWARD, Direction.OUTWARD)  # perpendicular
    assert adversarial.magnitude >= 4.0 and adversarial.intent is Intent.ADVERSARIAL
    collaborative = CollaborativeAgent(FORCES).act(rng, arm, 1.0)
    assert collaborative.direction is Direction.LEFT  # pushes the centre of mass to the grasp
    assert collaborative.magnitude <= 4.0 and collaborative.intent is Intent.COLLABORATIVE


def test_mixed_agent_helps_with_the_given_probability():
    rng = np.random.default_rng(2)
    intents = [MixedAgent(0.3, FORCES).act(rng, np.array([0.0, 0.05]), 1.0).intent
               for _ in range(2000)]
    share = np.mean([i is Intent.COLLABORATIVE for i in intents])
    assert share == pytest.approx(0.3, abs=0.04)


def test_bad_agent_settings():
    with pytest.raises(ValueError, match="p_help"):
        MixedAgent(1.5)
    with pytest.raises(ValueError, match="unknown second agent 'friendly'"):
        make_agent("friendly")


def test_role_forces_are_exact_vectors():
    from mixadv_ros.learning.agents import PersonAgent

    rng = np.random.default_rng(3)
    arm = np.array([0.06, 0.03])
    unit = arm / np.linalg.norm(arm)
    for _ in range(20):
        attack = AdversarialAgent(FORCES).act(rng, arm, 1.0)
        assert abs(attack.force[:2] @ unit) < 1e-9  # all of it twists the object
        assert attack.offset @ unit > 0  # ... at a point beyond the centre of mass
        assert np.linalg.norm(attack.force) == pytest.approx(attack.magnitude)
        helps = CollaborativeAgent(FORCES).act(rng, arm, 1.0)
        assert helps.force[:2] @ unit == pytest.approx(-helps.magnitude)  # no torque
        assert helps.offset is None and helps.torque == 0.0
    assert PersonAgent(0.04).help_probability(arm) == 1.0


def test_person_helps_fragile_grasps_and_challenges_robust_ones():
    from mixadv_ros.learning.agents import PersonAgent

    rng = np.random.default_rng(4)
    person = make_agent("person", FORCES)
    assert isinstance(person, PersonAgent) and person.help_lever == 0.04
    fragile = [person.act(rng, np.array([0.07, 0.0]), 1.0).intent for _ in range(200)]
    assert all(i is Intent.COLLABORATIVE for i in fragile)
    robust = [person.act(rng, np.array([0.004, 0.0]), 1.0).intent for _ in range(2000)]
    assert np.mean([i is Intent.COLLABORATIVE for i in robust]) == pytest.approx(0.1, abs=0.03)
    assert person.act(rng, None, 1.0).intent is Intent.ADVERSARIAL
    with pytest.raises(ValueError, match="help_lever"):
        PersonAgent(0.0)
    with pytest.raises(ValueError, match="help_band"):
        CollaborativeAgent(FORCES, (2.0, 1.0))


def test_a_capped_person_attacks_even_the_most_fragile_grasp_sometimes():
    from mixadv_ros.learning.agents import PersonAgent

    rng = np.random.default_rng(6)
    capped = make_agent("person", FORCES, help_cap=0.5)
    assert isinstance(capped, PersonAgent) and capped.help_cap == 0.5
    far = np.array([0.07, 0.0])
    fragile = [capped.act(rng, far, 1.0).intent for _ in range(2000)]
    assert np.mean([i is Intent.COLLABORATIVE for i in fragile]) == pytest.approx(0.5, abs=0.04)
    # Below the cap it is the person agent: min(cap, |lever arm| / help_lever).
    assert capped.help_probability(np.array([0.004, 0.0])) == pytest.approx(0.1)
    assert make_agent("person", FORCES, help_cap=0.0).help_probability(far) == 0.0
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="help_cap"):
            PersonAgent(help_cap=bad)


def test_a_reseating_helper_makes_the_same_draws_as_the_pushing_one():
    """help_mode reseat turns the helper's push into the second hand's help
    (AgentForce.reseat) towards the grasp, from the same random draws; attacks and the
    random agent never reseat."""
    from mixadv_ros.learning.agents import PersonAgent

    arm = np.array([0.05, 0.02])
    for kind in ("collaborative", "mixed", "person"):
        push = make_agent(kind, FORCES, p_help=0.5, help_cap=0.5)
        reseat = make_agent(kind, FORCES, p_help=0.5, help_cap=0.5, help_mode="reseat")
        a, b = np.random.default_rng(3), np.random.default_rng(3)
        for _ in range(50):
            pushed, helped = push.act(a, arm, 1.0), reseat.act(b, arm, 1.0)
            assert np.array_equal(pushed.force, helped.force)
            assert pushed.intent is helped.intent and not pushed.reseat
            assert helped.reseat == (helped.intent is Intent.COLLABORATIVE)
    for _ in range(20):  # a grasp at the centre of mass: nothing to move, a gentle push
        centred = make_agent("collaborative", FORCES, help_mode="reseat").act(
            np.random.default_rng(1), np.zeros(2), 1.0)
        assert not centred.reseat
    assert not any(make_agent("random", FORCES, help_mode="reseat").act(
        np.random.default_rng(k), arm, 1.0).reseat for k in range(20))
    for bad in ("slide", "", None):
        with pytest.raises(ValueError, match="help_mode"):
            PersonAgent(help_mode=bad)
        with pytest.raises(ValueError, match="help_mode"):
            make_agent("mixed", FORCES, help_mode=bad)


def test_agent_force_checks_its_vector():
    from mixadv_ros.learning.agents import AgentForce

    with pytest.raises(ValueError, match="horizontal"):
        AgentForce(Direction.LEFT, 1.0, Intent.UNKNOWN, np.array([1.0, 0.0, 1.0]))
    push = AgentForce.push(np.array([0.0, -3.0]), Intent.ADVERSARIAL, np.array([0.01, 0.0]))
    assert push.direction is Direction.OUTWARD and push.torque == pytest.approx(-0.03)


def test_the_attack_pushes_beyond_the_centre_of_mass_along_the_lever_arm():
    from mixadv_ros.learning.agents import DEFAULT_TWIST_OFFSET

    rng = np.random.default_rng(5)
    arm = np.array([0.03, -0.04])
    unit = arm / np.linalg.norm(arm)
    # The adversarial role of every agent that has one (the person, with a help lever
    # of 1 km, always attacks).
    for agent in (AdversarialAgent(FORCES), MixedAgent(0.0, FORCES),
                  make_agent("person", FORCES, help_lever=1000.0)):
        attack = agent.act(rng, arm, 1.0)
        assert attack.intent is Intent.ADVERSARIAL
        assert attack.offset == pytest.approx(DEFAULT_TWIST_OFFSET * unit)
        assert abs(attack.force[:2] @ attack.offset) < 1e-9  # offset perpendicular to F:
        # torque.z (offset x force) gives the bridge back the same point (contract C2)
        assert abs(attack.torque) == pytest.approx(DEFAULT_TWIST_OFFSET * attack.magnitude)
    at_com = AdversarialAgent(FORCES, twist_offset=0.0).act(rng, arm, 1.0)
    assert at_com.offset is None and at_com.torque == 0.0
    centred = AdversarialAgent(FORCES).act(rng, None, 1.0)  # no lever arm: random axis
    assert np.linalg.norm(centred.offset) == pytest.approx(DEFAULT_TWIST_OFFSET)
    random_push = RandomAgent(FORCES).act(rng, arm, 1.0)  # the paper's test forces
    assert random_push.offset is None
    for bad in (-0.01, float("nan")):
        with pytest.raises(ValueError, match="twist_offset"):
            AdversarialAgent(FORCES, bad)
        with pytest.raises(ValueError, match="twist_offset"):
            make_agent("person", FORCES, twist_offset=bad)


def test_a_pulling_attacker_makes_the_same_draws_as_the_twisting_one():
    """attack_mode pull turns the twist into the second hand's pull (AgentForce.pull)
    along the lever arm, away from the grasp, from the same random draws (magnitude in
    the upper half of the range); helps and the random agent never pull, and a pull is
    not also a reseat."""
    from mixadv_ros.learning.agents import AdversarialAgent, AgentForce

    arm = np.array([0.03, -0.04])
    for kind in ("adversarial", "mixed", "person"):
        twist = make_agent(kind, FORCES, p_help=0.5, help_cap=0.5, help_mode="reseat")
        pull = make_agent(kind, FORCES, p_help=0.5, help_cap=0.5, help_mode="reseat",
                          attack_mode="pull")
        a, b = np.random.default_rng(4), np.random.default_rng(4)
        for _ in range(50):
            twisted, pulled = twist.act(a, arm, 1.0), pull.act(b, arm, 1.0)
            assert twisted.intent is pulled.intent and not twisted.pull
            assert pulled.pull == (pulled.intent is Intent.ADVERSARIAL)
            assert not (pulled.pull and pulled.reseat)
            if pulled.pull:
                assert pulled.magnitude == pytest.approx(twisted.magnitude)
                assert pulled.offset is None and pulled.torque == 0.0
                assert pulled.force[:2] @ arm == pytest.approx(pulled.magnitude * 0.05)
            else:
                assert np.array_equal(twisted.force, pulled.force) and pulled.reseat
    centred = AdversarialAgent(FORCES, attack_mode="pull").act(np.random.default_rng(2),
                                                                np.zeros(2), 1.0)
    assert centred.pull and np.hypot(*centred.force[:2]) > 0  # a random axis
    assert not any(make_agent("random", FORCES, attack_mode="pull").act(
        np.random.default_rng(k), arm, 1.0).pull for k in range(20))
    with pytest.raises(ValueError, match="not both"):
        AgentForce.push(np.array([1.0, 0.0]), Intent.ADVERSARIAL, reseat=True, pull=True)
    for bad in ("shove", "", None):
        with pytest.raises(ValueError, match="attack_mode"):
            AdversarialAgent(attack_mode=bad)
        with pytest.raises(ValueError, match="attack_mode"):
            make_agent("random", FORCES, attack_mode=bad)
