"""msg_docs against the code (issue 9, "a real arm from the documents alone"): every node
parameter with its default, the camera a real cell must match, the image encoding, the
terminal headers' frame, the learner's default checkpoint, the C2/C3/C4 contracts, and
complete table rows."""

import dataclasses
import math
import re
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time
from std_msgs.msg import Header

from mixadv_ros.cell.camera import TopCamera
from mixadv_ros.cell.cell import CellConfig
from mixadv_ros.graph import contract
from mixadv_ros.nodes.grasp_planner import PlannerConfig
from mixadv_ros.nodes.learner import DEFAULT_CHECKPOINT, LearnerNodeConfig
from mixadv_ros.nodes.perturber import PerturberConfig
from mixadv_ros.nodes.sim_bridge import SimBridgeConfig

DOCS = Path(__file__).resolve().parents[1] / "msg_docs"
TOPICS = (DOCS / "topics.md").read_text()
CONVENTIONS = (DOCS / "conventions.md").read_text()


def _section(title: str) -> str:
    start = TOPICS.index(f"## {title}")
    end = TOPICS.find("\n## ", start + 3)
    return TOPICS[start:end if end > 0 else None]


def _documented_default(value) -> str:
    if isinstance(value, bool):
        return "`true`" if value else "`false`"
    if isinstance(value, str):
        return '`""`' if value == "" else f"`{value}`"
    if isinstance(value, tuple):
        return "`[" + ", ".join(f"'{v}'" if isinstance(v, str) else str(v)
                                for v in value) + "]`"
    return f"`{value}`"


@pytest.mark.parametrize("config, section", [
    (SimBridgeConfig, "Sim bridge parameters"), (PlannerConfig, "Grasp planner parameters"),
    (PerturberConfig, "Perturber parameters"), (LearnerNodeConfig, "Learner parameters")])
def test_every_parameter_is_documented_with_its_default(config, section):
    text = _section(section)
    for f in dataclasses.fields(config):
        if "description" not in f.metadata:
            continue
        row = re.search(rf"^\| `{f.name}` \| (.*?) \|", text, re.M)
        assert row, f"{config.__name__}.{f.name} is not in the table of {section!r}"
        assert row.group(1) == _documented_default(f.default), (f.name, row.group(1))


def test_the_bridge_table_names_force_duration_and_the_pacing_and_skew_parameters():
    text = _section("Sim bridge parameters")
    cell = CellConfig()
    assert f"| `force_duration` (not a parameter) | `{cell.force_duration}` |" in text
    assert f"then `post_force_time` ({cell.post_force_time} s)" in text
    for name in ("max_clock_skew", "pace_to_learner", "max_unlearned_episodes",
                 "pace_timeout"):
        assert f"| `{name}` |" in text


def test_the_camera_of_the_docs_is_the_cells_camera():
    config = CellConfig()
    camera = TopCamera(config.image_size, config.image_size, config.fovy_deg,
                       config.camera_height)
    text = _section("The camera")
    assert f"= {config.fovy_deg:.3f}°" in text
    assert f"= {camera.focal_px:.1f} px" in text
    assert f"({camera.cx:.1f}, {camera.cy:.1f}) px" in text
    assert f"{1 / camera.metres_per_pixel:.0f} px per metre" in text
    assert f"position (0, 0, {config.camera_height})" in text
    pose = contract.camera_pose_msg(camera, Time())
    q = pose.pose.orientation
    assert f"orientation (x, y, z, w) = ({q.x:g}, {q.y:g}, {q.z:g}, {q.w:g})" in text
    lifted = config.camera_height / (config.camera_height - (config.lift_height + 0.02))
    assert f"≈ {lifted:.2f} × the table scale" in text
    assert "will not transfer" in text  # the warning for a real camera


def test_images_terminal_headers_and_the_learners_checkpoint_are_documented():
    import numpy as np

    msg = contract.image_to_msg(np.zeros((285, 285, 3), np.uint8), Time())
    text = _section("Images")
    assert f'`encoding = "{msg.encoding}"`' in text and f"`step = {msg.step}`" in text
    assert f"`is_bigendian = {msg.is_bigendian}`" in text
    assert Header(stamp=Time()).frame_id == "" and "is the empty string" in TOPICS
    assert f"The default `checkpoint` is `{DEFAULT_CHECKPOINT}`" in TOPICS


def test_contracts_c2_c3_c4_and_the_tolerances_are_documented():
    wrenches = _section("Wrenches (contract C2)")
    assert "**any horizontal direction**" in wrenches and "com + (F × τ) / |F|²" in wrenches
    assert "| `episode/learned` | std_msgs/Header | learned (RELIABLE, VOLATILE, KEEP_LAST 100)" \
        in TOPICS
    assert '`"dropped: <reason>"`' in TOPICS
    assert f"at most {contract.MAX_WRENCH_FORCE:g} N" in CONVENTIONS
    assert f"at most {contract.MAX_WRENCH_OFFSET:g} m" in CONVENTIONS
    for term in ("**Horizontal / \"vertical\"**", "**\"Outside\" the image**",
                 "**\"Axis-aligned\"**", "**Stamps** (contract C4)"):
        assert term in CONVENTIONS


def test_every_row_of_the_cell_topic_table_has_all_six_columns():
    table = _section("Topics of a cell")
    rows = [line for line in table.splitlines() if line.startswith("| `")]
    assert len(rows) > 15
    for row in rows:
        cells = re.split(r"(?<!\\)\|", row.strip())[1:-1]
        assert len(cells) == 6, row
    assert any(r.startswith("| `grasp_planner/weights_iteration` | std_msgs/UInt32 | latched "
                            "| — |") for r in rows)
    assert math.isfinite(CellConfig().fovy_deg)
