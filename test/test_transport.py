"""The Fast DDS profile of every mixadv_ros process (graph.transport): writers send a
heartbeat every 0.1 s, so a reliable sample is acknowledged (and a lost one repaired)
within about that, not Fast DDS's 3 s; a profile of the user's own is kept."""

import xml.etree.ElementTree as ElementTree

from mixadv_ros.graph.transport import (
    PROFILE,
    acknowledgement_times,
    use_transport_profile,
)
from mixadv_ros.tools.processes import node_env


def test_the_profile_is_used_unless_the_user_has_one_or_another_rmw():
    env: dict[str, str] = {}
    assert use_transport_profile(env) and env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(PROFILE)
    own = {"FASTDDS_DEFAULT_PROFILES_FILE": "/lab/profile.xml"}
    assert not use_transport_profile(own) and "FASTRTPS_DEFAULT_PROFILES_FILE" not in own
    cyclone = {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}
    assert not use_transport_profile(cyclone) and len(cyclone) == 1
    assert node_env(7, base={})["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(PROFILE)
    assert node_env(7, base={"FASTRTPS_DEFAULT_PROFILES_FILE": "/lab/p.xml"})[
        "FASTRTPS_DEFAULT_PROFILES_FILE"] == "/lab/p.xml"


def test_the_profile_file_sets_a_heartbeat_of_a_tenth_of_a_second():
    ns = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ElementTree.parse(PROFILE).getroot()
    (writer,) = root.findall("p:publisher", ns)
    assert writer.get("is_default_profile") == "true"
    period = writer.find("p:times/p:heartbeatPeriod", ns)
    seconds = int(period.find("p:sec", ns).text) + int(period.find("p:nanosec", ns).text) * 1e-9
    assert seconds == 0.1


def test_with_the_profile_a_reliable_message_is_acknowledged_within_a_second():
    # Fast DDS's default period (3 s) gives 2.7 s here (python -m mixadv_ros.graph.transport).
    times = acknowledgement_times(profile=True, messages=3)
    assert len(times) == 3 and max(times) < 1.0, times
