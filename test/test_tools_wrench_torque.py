"""Contract C2 end to end at the learner's assembler: an ``episode/wrench`` with a
torque.z (a push off the centre of mass, as the bridge records it) is a valid part, not a
malformed one. Found by the graph benchmark: the learner dropped every off-centre push of
the mixed agent as "wrench must be a horizontal force", and the synchronised planner then
waited for weights that never came in time."""

import dataclasses

import numpy as np
from synthetic_episodes import camera_messages, make_episodes

from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import stamp_from_key
from mixadv_ros.graph.transitions import TransitionAssembler


def _feed(assembler, messages):
    out = []
    for topic, msg in messages:
        out += assembler.add(topic, msg, "/cell0")
    return out


def test_an_off_centre_push_is_assembled_into_a_transition():
    assembler = TransitionAssembler()
    _feed(assembler, camera_messages())
    episode = make_episodes(1, seed=4, outcomes=("withstood",))[0]
    messages = []
    for topic, msg in episode.messages():
        if topic == contract.EPISODE_WRENCH:
            # 6 N along +x applied 3 cm off the centre of mass: torque.z = 0.03 * -6
            msg = contract.wrench_to_msg(np.array([6.0, 0.0, 0.0]),
                                         stamp_from_key(episode.key), torque_z=-0.18)
        messages.append((topic, msg))
    assembled = _feed(assembler, messages)
    assert len(assembled) == 1, dataclasses.asdict(assembler.stats)
    assert assembler.stats.dropped_malformed == 0
    assert assembled[0].transition.force_applied and not assembled[0].transition.snatched


def test_a_torque_about_x_is_still_malformed():
    assembler = TransitionAssembler()
    _feed(assembler, camera_messages())
    episode = make_episodes(1, seed=5, outcomes=("withstood",))[0]
    messages = []
    for topic, msg in episode.messages():
        if topic == contract.EPISODE_WRENCH:
            msg.wrench.torque.x = 0.5
        messages.append((topic, msg))
    assert _feed(assembler, messages) == []
    assert assembler.stats.dropped_malformed >= 1  # the part, then its episode
