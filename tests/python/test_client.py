"""Client against a real trajopt-server: robots, scenes, plans, streams, errors,
and the README's quick start as a user runs it."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import grpc
import numpy as np
import pytest
from support import DEMO, DEMO_GOAL, DEMO_START, SOURCE_DIR

from trajopt_client import (Box, Capsule, Client, Cylinder, Mesh, PlanOptions, PlanResult, Pose,
                            PoseGoal, Progress, Robot, Scene, Sphere, TrajoptError, pb,
                            plan_request)

JOINTS = [f"joint_{i}" for i in range(1, 8)]
# Far from the arm, so that any plan in it is collision-free.
SHAPES = Scene([
    Box("crate", size_m=(0.2, 0.3, 0.4), pose=Pose((-1.5, 0.0, 0.2))),
    Sphere("ball", radius_m=0.1, pose=Pose((0.0, -1.5, 0.5))),
    Cylinder("post", radius_m=0.05, length_m=1.0,
             pose=Pose((0.0, 1.5, 0.5), (0.0, 0.0, 0.7071068, 0.7071068))),
    Capsule("rail", radius_m=0.03, length_m=0.8, pose=Pose((1.5, 1.5, 0.3))),
    Mesh("wedge", vertices_m=np.array([[0, 0, 0], [0.3, 0, 0], [0, 0.3, 0], [0, 0, 0.3]]),
         triangles=np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]),
         pose=Pose((-1.5, -1.5, 0.0))),
])


def test_the_tests_import_the_installed_package(venv_python: Path) -> None:
    import trajopt_client

    assert trajopt_client.__file__.startswith(str(venv_python.parent.parent))
    assert str(SOURCE_DIR / "client") not in trajopt_client.__file__


def test_registers_the_demo_robot_with_its_group(client: Client, demo_robot: Robot) -> None:
    assert demo_robot.robot_id.startswith("sha256:")
    assert demo_robot.name == "demo_arm"
    assert demo_robot.base_joint_type == "FIXED"
    assert demo_robot.joint_names == JOINTS
    assert demo_robot.groups == {"arm": JOINTS}
    assert demo_robot.lower_limits.shape == demo_robot.upper_limits.shape == (7,)
    assert np.all(demo_robot.lower_limits < demo_robot.upper_limits)
    assert "tool_tip" in demo_robot.link_names
    assert demo_robot.mesh_count == 0

    again = client.register_robot(DEMO / "demo_arm.urdf", DEMO / "demo_arm.srdf")
    assert again.robot_id == demo_robot.robot_id
    assert again.already_registered


def test_joint_limits_yaml_goes_with_the_robot(client: Client, demo_robot: Robot,
                                               tmp_path: Path) -> None:
    limits = tmp_path / "joint_limits.yaml"
    limits.write_text("joint_limits:\n  joint_1: {has_acceleration_limits: true, "
                      "max_acceleration: 2.0}\n")
    limited = client.register_robot(DEMO / "demo_arm.urdf", DEMO / "demo_arm.srdf", limits)
    assert limited.robot_id != demo_robot.robot_id

    limits.write_text("joint_limits:\n  no_such_joint: {max_acceleration: 2.0}\n")
    with pytest.raises(TrajoptError) as caught:
        client.register_robot(DEMO / "demo_arm.urdf", DEMO / "demo_arm.srdf", limits)
    assert (caught.value.code, caught.value.reason) == (
        grpc.StatusCode.INVALID_ARGUMENT, "MOVEIT_YAML_INVALID_FIELD")


def test_a_robot_without_collision_geometry_needs_consent(client: Client,
                                                          tmp_path: Path) -> None:
    (tmp_path / "ghost.urdf").write_text(
        '<robot name="ghost"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
        '<parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
    with pytest.raises(TrajoptError) as caught:
        client.register_robot(tmp_path / "ghost.urdf")
    assert caught.value.reason == "NO_COLLISION_GEOMETRY"
    ghost = client.register_robot(tmp_path / "ghost.urdf", allow_no_collision_geometry=True)
    assert ghost.joint_names == ["j"]


def test_fixed_joints_place_a_planar_base_outside_a_wall(client: Client,
                                                         demo_robot: Robot) -> None:
    planar = client.register_robot(DEMO / "demo_arm.urdf", DEMO / "demo_arm.srdf",
                                   base_joint_type="planar")
    assert planar.joint_names == ["base_x", "base_y", "base_yaw", *JOINTS]
    assert planar.robot_id != demo_robot.robot_id
    # A wall where the base stands by default; 5 m along x it is clear.
    wall = Scene([Box("wall", size_m=(1.0, 1.0, 3.0), pose=Pose((0.0, 0.0, 1.5)))])
    options = PlanOptions(time_limit_s=5.0, safety_margin_m=0.02, acceleration_scaling=0.5)
    home = [0.0, 0.3, 0.0, 1.6, 0.0, 1.2, 0.0]
    inside = client.plan(planar, "arm", home, [0.1] * 7, scene=wall, options=options)
    assert not inside.collision_free
    assert (inside.first_contact.other, inside.first_contact.time) == ("wall", 0.0)
    clear = client.plan(planar, "arm", home, [0.1] * 7, scene=wall, options=options,
                        fixed_joints={"base_x": 5.0})
    assert clear.success, clear.message


def test_creates_a_scene_from_moveit_yaml(client: Client) -> None:
    scene = client.create_scene(Scene.from_moveit_yaml(DEMO / "scene.yaml"))
    assert scene.version == 1
    assert scene.object_ids == ("table", "shelf_left", "shelf_right", "shelf_bottom",
                                "shelf_middle", "shelf_top", "shelf_back")


def test_creates_a_scene_from_python_shapes_under_a_chosen_id(client: Client) -> None:
    scene = client.create_scene(SHAPES, scene_id="python-shapes")
    assert (scene.scene_id, scene.version) == ("python-shapes", 1)
    assert scene.object_ids == ("crate", "ball", "post", "rail", "wedge")


def assert_timed_trajectory(result: PlanResult) -> None:
    n = len(result.times)
    assert n >= 2
    assert result.joint_names == JOINTS
    for values in (result.positions, result.velocities, result.accelerations):
        assert values.shape == (n, 7) and values.dtype == np.float64
    assert result.times[0] == 0.0
    assert np.all(np.diff(result.times) > 0)
    assert result.times[-1] == pytest.approx(result.duration_s, abs=1e-6)
    np.testing.assert_allclose(result.velocities[[0, -1]], 0.0, atol=1e-9)


def test_plans_a_joint_goal_around_the_shelf_into_numpy_arrays(client: Client,
                                                               demo_robot: Robot) -> None:
    scene = client.create_scene(Scene.from_moveit_yaml(DEMO / "scene.yaml"))
    result = client.plan(demo_robot, "arm", DEMO_START, DEMO_GOAL, scene=scene,
                         request_id="python-joint-goal")
    assert result.request_id == "python-joint-goal"
    assert result.success and result.collision_free and result.within_limits
    assert result.first_contact is None
    assert result.termination == "CONVERGED"
    assert result.iteration_count >= 1
    assert_timed_trajectory(result)
    np.testing.assert_allclose(result.positions[0], DEMO_START, atol=1e-9)
    np.testing.assert_allclose(result.positions[-1], DEMO_GOAL, atol=1e-3)
    assert result.timings.total_s > 0 and result.timings.optimize_s > 0


def test_plans_by_joint_name_in_an_inline_scene_with_options(client: Client,
                                                             demo_robot: Robot) -> None:
    start = dict(zip(JOINTS, DEMO_START))
    goal = dict(zip(reversed(JOINTS), reversed(DEMO_GOAL)))  # order does not matter
    result = client.plan(demo_robot, "arm", start, goal, scene=SHAPES,
                         options=PlanOptions(num_steps=15, velocity_scaling=0.5,
                                             control_period_s=0.05))
    assert result.success
    assert_timed_trajectory(result)
    np.testing.assert_allclose(np.diff(result.times)[:-1], 0.05, atol=1e-9)


def demo_tool_tip_pose(pitches: tuple[float, float, float]) -> Pose:
    """X_W,tool_tip of the demo arm with its roll joints at zero and
    joint_2, joint_4, joint_6 at `pitches`: then it is a chain in the x-z
    plane, links of 0.4, 0.32 and 0.22 m from the shoulder at z = 0.3."""
    position = np.array([0.0, 0.0, 0.3])
    angle = 0.0
    for pitch, length in zip(pitches, (0.4, 0.32, 0.22)):
        angle += pitch
        position += length * np.array([np.sin(angle), 0.0, np.cos(angle)])
    return Pose(tuple(position), (0.0, np.sin(angle / 2), 0.0, np.cos(angle / 2)))


def test_plans_a_pose_goal(client: Client, demo_robot: Robot) -> None:
    target = demo_tool_tip_pose((0.3, 1.0, 0.5))
    result = client.plan(demo_robot.robot_id, "arm", [0.0, 0.3, 0.0, 1.6, 0.0, 1.2, 0.0],
                         PoseGoal("tool_tip", target))
    assert result.success, result.message
    assert result.goal_error < 1e-3


def test_a_request_built_by_hand_reaches_fields_plan_options_does_not_name(
        client: Client, demo_robot: Robot) -> None:
    request = plan_request(demo_robot, "arm", DEMO_START, DEMO_GOAL, request_id="by-hand")
    request.init_strategy = pb.INIT_STRATEGY_STRAIGHT_LINE
    result = client.plan_proto(request)
    assert (result.request_id, result.init_count) == ("by-hand", 1)


def test_streams_progress_then_the_result_with_a_progress_bar(
        client: Client, demo_robot: Robot, capsys: pytest.CaptureFixture[str]) -> None:
    scene = client.create_scene(Scene.from_moveit_yaml(DEMO / "scene.yaml"))
    events = list(client.plan_stream(demo_robot, "arm", DEMO_START, DEMO_GOAL, scene=scene,
                                     options=PlanOptions(max_iterations=40),
                                     progress_bar=True))
    *progress, result = events
    assert isinstance(result, PlanResult) and result.success
    assert all(isinstance(p, Progress) for p in progress)
    iterations = [p.iteration for p in progress]
    assert iterations == list(range(1, result.iteration_count + 1))
    assert all(np.isfinite(p.merit) and p.elapsed_s >= 0 for p in progress)
    bar = capsys.readouterr().err
    assert re.search(rf"plan: .*{len(progress)}/40", bar), bar


def test_leaving_a_stream_early_cancels_it_and_the_client_goes_on(client: Client,
                                                                 demo_robot: Robot) -> None:
    stream = client.plan_stream(demo_robot, "arm", DEMO_START, DEMO_GOAL)
    assert isinstance(next(stream), Progress)
    stream.close()
    assert client.plan(demo_robot, "arm", DEMO_START, DEMO_GOAL).success


def test_errors_carry_the_code_the_reason_and_the_field(client: Client,
                                                        demo_robot: Robot) -> None:
    with pytest.raises(TrajoptError) as caught:
        client.plan(demo_robot, "arm", DEMO_START, DEMO_GOAL[:3])
    error = caught.value
    assert error.code == grpc.StatusCode.INVALID_ARGUMENT
    assert error.reason == "JOINT_COUNT_MISMATCH"
    assert error.field == "goal.joint.state.positions"
    assert "3 values" in error.message

    with pytest.raises(TrajoptError) as caught:
        list(client.plan_stream("sha256:none", "arm", DEMO_START, DEMO_GOAL))
    assert (caught.value.code, caught.value.reason, caught.value.field) == (
        grpc.StatusCode.NOT_FOUND, "UNKNOWN_ROBOT", "robot_id")


def test_an_unreachable_server_is_a_trajopt_error_without_a_reason(server: str) -> None:
    closed = server.rsplit(":", 1)[0] + ":1"
    with Client(closed, timeout_s=1) as unreachable:
        with pytest.raises(TrajoptError) as caught:
            unreachable.register_robot(DEMO / "demo_arm.urdf", DEMO / "demo_arm.srdf")
    assert caught.value.code in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED)
    assert caught.value.reason is None


def test_the_readme_quick_start_runs_as_written(server: str, venv_python: Path) -> None:
    readme = (SOURCE_DIR / "client" / "python" / "README.md").read_text()
    section = readme.split("## Plan in ten lines", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)
    assert len(code.strip().splitlines()) <= 10
    assert "localhost:50051" in code
    done = subprocess.run([str(venv_python), "-c", code.replace("localhost:50051", server)],
                          cwd=SOURCE_DIR, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    success, iterations = done.stdout.split()[:2]
    assert success == "True" and int(iterations) >= 1
    assert "(11,) (11, 7) (11, 7)" in done.stdout
    assert "plan: " in done.stderr  # the progress bar


def test_lists_page_and_summarize_unless_asked_for_everything(client: Client,
                                                             demo_robot: Robot) -> None:
    for i in range(3):
        client.create_scene(SHAPES, scene_id=f"paged-{i}")
    summaries = client.list_scenes()
    one_by_one = client.list_scenes(page_size=1)
    assert [s.scene_id for s in one_by_one] == [s.scene_id for s in summaries]
    assert [s.scene_id for s in summaries] == sorted(s.scene_id for s in summaries)
    paged = {s.scene_id: s for s in summaries if s.scene_id.startswith("paged-")}
    assert sorted(paged) == ["paged-0", "paged-1", "paged-2"]
    assert all(len(s.objects) == 0 and s.object_count == 5 for s in paged.values())
    full = {s.scene_id: s for s in client.list_scenes(full=True)}
    assert [o.id for o in full["paged-1"].objects] == ["crate", "ball", "post", "rail", "wedge"]
    assert client.get_scene("paged-1").object_count == 5
    client.delete_scene("paged-2")
    assert "paged-2" not in {s.scene_id for s in client.list_scenes()}

    robots = client.list_robots()
    mine = next(r for r in robots if r.robot_id == demo_robot.robot_id)
    assert mine.dof_count == 7 and len(mine.joints) == 0
    everything = next(r for r in client.list_robots(full=True)
                      if r.robot_id == demo_robot.robot_id)
    assert [j.name for j in everything.joints] == JOINTS
    assert client.get_robot(demo_robot.robot_id).name == "demo_arm"

    with pytest.raises(TrajoptError) as caught:
        client.list_scenes(page_size=-1)
    assert caught.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert (caught.value.reason, caught.value.field) == ("INVALID_PAGE_SIZE", "page_size")


def test_a_stopped_stream_ends_with_its_best_result_so_far(client: Client,
                                                           demo_robot: Robot) -> None:
    scene = client.create_scene(Scene.from_moveit_yaml(DEMO / "scene.yaml"))
    request = plan_request(demo_robot, "arm", DEMO_START, DEMO_GOAL, scene=scene)
    request.num_steps = 1000  # slow enough to stop mid-solve
    request.sco.max_iterations.value = 1000
    request.sco.function_tolerance.value = 1e-12
    request.sco.step_tolerance.value = 1e-12
    events = []
    for event in client.plan_stream_proto(request):
        if not events:
            assert isinstance(event, Progress) and event.request_id
            assert client.cancel_plan(event.request_id) == 1
        events.append(event)
    result = events[-1]
    assert isinstance(result, PlanResult)
    assert all(isinstance(e, Progress) for e in events[:-1])
    assert result.termination == "CANCELLED", result.message
    assert result.positions.shape == (1000, 7)
    assert result.timings.validate_s > 0
    assert (result.scene_source, result.scene_id, result.scene_version) == (
        "STORED", scene.scene_id, 1)
    with pytest.raises(TrajoptError) as caught:
        client.cancel_plan(events[0].request_id)
    assert (caught.value.code, caught.value.reason) == (grpc.StatusCode.NOT_FOUND, "UNKNOWN_PLAN")
