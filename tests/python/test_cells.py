"""Cells through the Python client against a real trajopt-server: two demo
arms facing each other, one planned and committed, the other planned around
it in time; a stale commit and a misplaced one fail with their reasons."""

from __future__ import annotations

import math

import grpc
import numpy as np
import pytest
from support import DEMO

from trajopt_client import CellRef, CellRobot, Client, Pose, Robot, TrajoptError

TILT = 0.75  # the left arm's joint_2 throughout its swing
REACH = 0.8  # the right arm's joint_2 at its goal
LEFT_GOAL = {"joint_1": -math.pi / 2, "joint_2": TILT, **{f"joint_{i}": 0.0 for i in range(3, 8)}}
RIGHT_GOAL = {"joint_1": 0.0, "joint_2": REACH, **{f"joint_{i}": 0.0 for i in range(3, 8)}}


def facing_arms(client: Client, robot: Robot) -> CellRef:
    return client.create_cell([
        CellRobot("left", robot, start={"joint_1": math.pi / 2, "joint_2": TILT}),
        CellRobot("right", robot, Pose((0.9, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0))),
    ])


def test_a_second_arm_is_planned_around_the_first_in_time(client: Client,
                                                          demo_robot: Robot) -> None:
    cell = facing_arms(client, demo_robot)
    assert cell.revision == 1
    left = client.plan_in_cell(cell, "left", "arm", LEFT_GOAL, 0.0, commit=True)
    assert left.result.success, left.result.message
    assert (left.revision, left.committed_revision) == (1, 2)
    right = client.plan_in_cell(cell.cell_id, "right", "arm", RIGHT_GOAL, 0.0, commit=True)
    assert right.result.success, right.result.message
    assert right.committed_revision == 3
    assert right.result.times[0] == 0.0 and np.all(np.diff(right.result.times) > 0)
    stored = client.get_cell(cell.cell_id)
    assert stored.revision == 3
    assert [m.robot for m in stored.motions] == ["left", "right"]

    # A motion must start where the robot is.
    with pytest.raises(TrajoptError) as elsewhere:
        client.commit_motion(CellRef(cell.cell_id, 3), "left", 20.0, ["joint_2"], [0.0, 2.0],
                             [[0.0], [TILT]])
    assert elsewhere.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert elsewhere.value.reason == "START_MISMATCH"
    # A commit against an old revision loses.
    with pytest.raises(TrajoptError) as stale:
        client.commit_motion(CellRef(cell.cell_id, 2), "left", 20.0, ["joint_2"], [0.0, 2.0],
                             [[TILT], [0.0]])
    assert stale.value.code == grpc.StatusCode.ABORTED
    assert stale.value.reason == "CELL_REVISION_STALE"
    moved = client.commit_motion(CellRef(cell.cell_id, 3), "left", 20.0, ["joint_2"], [0.0, 2.0],
                                 [[TILT], [0.0]])
    assert moved.revision == 4
    client.delete_cell(cell.cell_id)
    with pytest.raises(TrajoptError) as gone:
        client.get_cell(cell.cell_id)
    assert gone.value.reason == "UNKNOWN_CELL"


def test_a_cell_robot_the_cell_lacks_names_its_field(client: Client, demo_robot: Robot) -> None:
    cell = facing_arms(client, demo_robot)
    with pytest.raises(TrajoptError) as unknown:
        client.plan_in_cell(cell, "middle", "arm", RIGHT_GOAL, 0.0)
    assert unknown.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert unknown.value.reason == "UNKNOWN_CELL_ROBOT"
    assert unknown.value.field == "robot"
    client.delete_cell(cell.cell_id)
