"""User objects as MJCF files the way people write them (issue 9, defect 5): the single
top-level body whatever its name, its own ``<freejoint/>`` used instead of a second one,
and a clear refusal of files the cell cannot use."""

from __future__ import annotations

from pathlib import Path

import mujoco
import pytest

from mixadv_ros.cell import RobotCell, resolve_object
from mixadv_ros.cell.objects import OBJECT_BODY, load_object_spec
from mixadv_ros.cell.scene import OBJECT_PREFIX, build_cell_model

MENAGERIE_CUP = """<mujoco model="cup">
  <worldbody>
    <body name="cup" pos="0 0 0.1">
      <freejoint name="cup_joint"/>
      <geom type="cylinder" size="0.025 0.04" pos="0 0 0.04" density="500"/>
    </body>
  </worldbody>
</mujoco>
"""


def write(tmp_path: Path, text: str, name: str = "thing.xml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def free_joints(model: mujoco.MjModel) -> list[str]:
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]


def test_a_menagerie_style_object_with_its_own_name_and_freejoint_is_accepted(tmp_path):
    spec = resolve_object(write(tmp_path, MENAGERIE_CUP, "cup.xml"))
    assert load_object_spec(spec).body(OBJECT_BODY) is not None
    cell_model = build_cell_model(spec)
    model = cell_model.model
    assert free_joints(model) == ["object_free"]  # the file's own joint, not a second one
    assert model.body(cell_model.object_body).name == OBJECT_PREFIX + OBJECT_BODY
    cell = RobotCell(render=False)
    try:
        cell.reset(spec, seed=0)
        pose = cell.object_pose()
        assert abs(pose.z) < 0.005  # resting on the table, not left at the file's 0.1 m
    finally:
        cell.close()


def test_a_named_body_without_a_joint_gets_the_cells_free_joint(tmp_path):
    text = MENAGERIE_CUP.replace('<freejoint name="cup_joint"/>', "")
    model = build_cell_model(resolve_object(write(tmp_path, text))).model
    assert free_joints(model) == ["object_free"]


def test_several_top_level_bodies_are_refused_saying_so(tmp_path):
    text = MENAGERIE_CUP.replace("</worldbody>", """<body name="saucer">
      <geom type="cylinder" size="0.05 0.005"/></body></worldbody>""")
    with pytest.raises(ValueError, match=r"2 top-level bodies \('cup', 'saucer'\)"):
        load_object_spec(resolve_object(write(tmp_path, text)))


def test_joints_other_than_one_free_joint_are_refused(tmp_path):
    hinge = MENAGERIE_CUP.replace('<freejoint name="cup_joint"/>',
                                  '<joint name="lid" type="hinge"/>')
    with pytest.raises(ValueError, match=r"joints the cell cannot use: lid \(hinge\)"):
        load_object_spec(resolve_object(write(tmp_path, hinge)))
    child = MENAGERIE_CUP.replace("</body>", """<body name="handle"><freejoint/>
      <geom type="sphere" size="0.01"/></body></body>""", 1)
    with pytest.raises(ValueError, match="joints the cell cannot use"):
        load_object_spec(resolve_object(write(tmp_path, child)))


def test_an_empty_worldbody_and_a_body_without_geoms_are_refused(tmp_path):
    with pytest.raises(ValueError, match="no body in its worldbody"):
        load_object_spec(resolve_object(write(tmp_path, "<mujoco><worldbody/></mujoco>")))
    bare = '<mujoco><worldbody><body name="ghost"><freejoint/></body></worldbody></mujoco>'
    with pytest.raises(ValueError, match="body 'ghost' .* has no geoms"):
        load_object_spec(resolve_object(write(tmp_path, bare)))
