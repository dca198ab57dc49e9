"""The client: register robots, create scenes, plan (unary or streamed)."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Callable, TypeVar, Union

import grpc
import numpy as np

from trajopt_client._files import PathLike, decode_text, read_file
from trajopt_client._stubs import humanoid_pb2 as hpb
from trajopt_client._stubs import humanoid_pb2_grpc as humanoid_rpc
from trajopt_client._stubs import needle_pb2 as npb
from trajopt_client._stubs import needle_pb2_grpc as needle_rpc
from trajopt_client._stubs import trajopt_pb2 as pb
from trajopt_client._stubs import trajopt_pb2_grpc as rpc
from trajopt_client.errors import TrajoptError
from trajopt_client.meshes import bundle_meshes
from trajopt_client.needles import EntryBox, NeedleOptions, NeedlePlan, NeedleTarget, Vector
from trajopt_client.humanoid import WalkPhase, WalkPlan, walk_request
from trajopt_client.needles import needle_request
from trajopt_client.results import PlanResult, Progress, Robot
from trajopt_client.scene import Pose, Scene, SceneRef

# Joint values: in the group's DOF order, or by joint name.
JointValues = Union[Sequence[float], np.ndarray, Mapping[str, float]]

_BASE_JOINT_TYPES = {"srdf": pb.BASE_JOINT_TYPE_UNSPECIFIED, "fixed": pb.BASE_JOINT_TYPE_FIXED,
                     "planar": pb.BASE_JOINT_TYPE_PLANAR, "floating": pb.BASE_JOINT_TYPE_FLOATING}
_Response = TypeVar("_Response")


@dataclass(frozen=True)
class PoseGoal:
    """The pose X_WT of `link` at the last step, in the world; weights per
    axis (0 leaves that axis free in the optimization, though
    PlanResult.goal_error, and so success, measure the whole pose)."""

    link: str
    target: Pose
    position_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rotation_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class PlanOptions:
    """The knobs of one plan; None keeps the server's default."""

    # Waypoints including start and goal, in [2, 1000]; 0: the planner's
    # default (11, the paper's setting for arms).
    num_steps: int = 0
    # SCO iterations over all penalty rounds (also the progress bar's length).
    max_iterations: int | None = None
    # The optimization's time budget; the call's timeout_s bounds it too.
    time_limit_s: float | None = None
    # d_safe: obstacles closer than this are pushed away.
    safety_margin_m: float | None = None
    # MoveIt's scaling of the URDF's velocity and the acceleration limits
    # when the path is timed, in (0, 1].
    velocity_scaling: float = 1.0
    acceleration_scaling: float = 1.0
    # Points this far apart in time, in [0.001, 10]; None: one point per
    # waypoint.
    control_period_s: float | None = None


def _set_joints(values: JointValues, out: pb.JointState) -> None:
    if isinstance(values, Mapping):
        out.joint_names.extend(values.keys())
        out.positions.extend(float(v) for v in values.values())
    else:
        out.positions.extend(float(v) for v in np.asarray(values, float).ravel())


def plan_request(robot: Robot | str, group: str, start: JointValues,
                 goal: JointValues | PoseGoal, *, scene: SceneRef | Scene | None = None,
                 fixed_joints: Mapping[str, float] | None = None,
                 options: PlanOptions | None = None, request_id: str = "") -> pb.PlanRequest:
    """The trajopt.v1.PlanRequest that plan() and plan_stream() send (see
    Client.plan); set more of its fields and pass it to Client.plan_proto to
    reach options PlanOptions does not name."""
    options = options or PlanOptions()
    request = pb.PlanRequest(request_id=request_id,
                             robot_id=robot.robot_id if isinstance(robot, Robot) else robot,
                             group=group, num_steps=options.num_steps)
    if isinstance(scene, SceneRef):
        request.scene.CopyFrom(scene.to_proto())
    elif isinstance(scene, Scene):
        request.inline_scene.CopyFrom(scene.to_proto())
    _set_joints(start, request.start)
    if fixed_joints:
        _set_joints(fixed_joints, request.fixed_joints)
    if isinstance(goal, PoseGoal):
        pose = request.goal.pose
        pose.link = goal.link
        pose.target_pose.CopyFrom(goal.target.to_proto())
        pose.position_weights.x, pose.position_weights.y, pose.position_weights.z = \
            goal.position_weights
        pose.rotation_weights.x, pose.rotation_weights.y, pose.rotation_weights.z = \
            goal.rotation_weights
    else:
        _set_joints(goal, request.goal.joint.state)
    if options.max_iterations is not None:
        request.sco.max_iterations.value = options.max_iterations
    if options.time_limit_s is not None:
        request.sco.time_limit.FromNanoseconds(round(options.time_limit_s * 1e9))
    if options.safety_margin_m is not None:
        request.collision.safety_margin_m.value = options.safety_margin_m
    request.timing.max_velocity_scaling_factor = options.velocity_scaling
    request.timing.max_acceleration_scaling_factor = options.acceleration_scaling
    if options.control_period_s is not None:
        request.timing.control_period.FromNanoseconds(round(options.control_period_s * 1e9))
    return request


@dataclass(frozen=True)
class CellRobot:
    """A registered robot placed in a cell: `name` is unique in the cell (no
    "/"), `base_pose` its root link in the cell frame, `start` its joints
    before its first motion (joints not named: 0 clamped into the limits)."""

    name: str
    robot: Robot | str
    base_pose: Pose = Pose()
    start: Mapping[str, float] | None = None


@dataclass(frozen=True)
class CellRef:
    """A cell on the server at one revision (every commit adds 1)."""

    cell_id: str
    revision: int


@dataclass(frozen=True)
class CellPlan:
    """PlanInCell's answer: the timed result (times relative to
    start_time_s), the revision planned against and, when committed, the
    revision with the motion (0: not committed)."""

    result: PlanResult
    start_time_s: float
    revision: int
    committed_revision: int


def _duration_s(d: Any) -> float:
    return d.seconds + d.nanos * 1e-9


class Client:
    """One connection to a trajopt-server (or a load balancer in front of
    several). Every method raises TrajoptError when the call fails.

        client = Client("localhost:50051")
        robot = client.register_robot("demo_arm.urdf", "demo_arm.srdf")
    """

    def __init__(self, address: str, credentials: grpc.ChannelCredentials | None = None,
                 timeout_s: float = 60.0, max_message_bytes: int = 64 << 20) -> None:
        """
        Args:
            address: host:port of the server (any gRPC target: "dns:///...").
            credentials: TLS credentials (grpc.ssl_channel_credentials(...));
                None: plaintext.
            timeout_s: the deadline of every call, streams included.
            max_message_bytes: the largest message sent or received (a
                robot's meshes travel in one message).
        """
        options = [("grpc.max_send_message_length", max_message_bytes),
                   ("grpc.max_receive_message_length", max_message_bytes)]
        self._channel = (grpc.secure_channel(address, credentials, options)
                         if credentials is not None else grpc.insecure_channel(address, options))
        self._timeout_s = timeout_s
        self._robots = rpc.RobotServiceStub(self._channel)
        self._scenes = rpc.SceneServiceStub(self._channel)
        self._planner = rpc.PlannerServiceStub(self._channel)
        self._cells = rpc.CellServiceStub(self._channel)
        self._needles = needle_rpc.NeedlePlannerStub(self._channel)
        self._walks = humanoid_rpc.HumanoidPlannerStub(self._channel)

    def close(self) -> None:
        """Closes the channel; calls in flight are cancelled."""
        self._channel.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _call(self, method: Callable[..., _Response], request: Any) -> _Response:
        try:
            return method(request, timeout=self._timeout_s)
        except grpc.RpcError as error:
            raise TrajoptError.from_rpc_error(error) from error

    def _all_pages(self, method: Callable[..., Any], request: Any, field: str) -> list[Any]:
        """Every item of a list call (AIP-158), following next_page_token."""
        items: list[Any] = []
        while True:
            response = self._call(method, request)
            items.extend(getattr(response, field))
            if not response.next_page_token:
                return items
            request.page_token = response.next_page_token

    def register_robot(self, urdf_path: PathLike, srdf_path: PathLike | None = None,
                       joint_limits_path: PathLike | None = None, *,
                       package_paths: Iterable[PathLike] = (),
                       model_root: PathLike | None = None, base_joint_type: str = "srdf",
                       allow_no_collision_geometry: bool = False) -> Robot:
        """Registers the robot a URDF describes, with the collision meshes it
        names (resolved as trajopt_client.meshes says: package:// as ROS
        does, then the C++ client's rules). Idempotent: the id is a hash of
        what is sent.

        Args:
            urdf_path: the URDF file.
            srdf_path: its SRDF (planning groups, disabled collisions).
            joint_limits_path: MoveIt's joint_limits.yaml (acceleration
                limits that time the plans).
            package_paths: more folders to find ROS packages under.
            model_root: where the C++ rules' fallback paths must stay;
                None: the URDF's folder.
            base_joint_type: "srdf" (as MoveIt reads the SRDF: planar for a
                planar virtual joint, such as the PR2's world_joint, else
                fixed), "fixed", "planar" (x, y, yaw) or "floating".
            allow_no_collision_geometry: register a robot none of whose
                links has collision geometry (otherwise NO_COLLISION_GEOMETRY).
        """
        if base_joint_type not in _BASE_JOINT_TYPES:
            raise TrajoptError(grpc.StatusCode.INVALID_ARGUMENT, "UNKNOWN_BASE_JOINT_TYPE",
                               f"base_joint_type '{base_joint_type}': expected one of "
                               f"{', '.join(_BASE_JOINT_TYPES)}", "base_joint_type")
        urdf = decode_text(read_file(urdf_path, "URDF"), str(urdf_path), "URDF_PARSE_ERROR",
                          "urdf")
        request = pb.RegisterRobotRequest(
            urdf=urdf, meshes=bundle_meshes(urdf_path, package_paths, model_root),
            base_joint_type=_BASE_JOINT_TYPES[base_joint_type],
            allow_no_collision_geometry=allow_no_collision_geometry)
        if srdf_path is not None:
            request.srdf = decode_text(read_file(srdf_path, "SRDF"), str(srdf_path),
                                      "SRDF_PARSE_ERROR", "srdf")
        if joint_limits_path is not None:
            request.joint_limits_yaml = decode_text(
                read_file(joint_limits_path, "joint limits"), str(joint_limits_path),
                "MOVEIT_YAML_PARSE_ERROR", "joint_limits_yaml")
        response = self._call(self._robots.RegisterRobot, request)
        return Robot.from_proto(response.robot, response.already_registered)

    def create_scene(self, scene: Scene, scene_id: str = "") -> SceneRef:
        """Stores `scene` on the server, as version 1.

        Args:
            scene: the obstacles (Scene([...]) or Scene.from_moveit_yaml(path)).
            scene_id: the id to store it under; "": the server picks one.
        """
        wire = scene.to_proto()
        wire.scene_id = scene_id
        created = self._call(self._scenes.CreateScene, pb.CreateSceneRequest(scene=wire))
        return SceneRef(created.scene_id, created.version, tuple(o.id for o in created.objects))

    def list_robots(self, *, full: bool = False, page_size: int = 0) -> list[pb.Robot]:
        """Every robot the server holds for this client, page by page.

        Args:
            full: with joints, groups and link names (as get_robot); False:
                summaries (id, name, dof_count, mesh_count, total_size_bytes).
            page_size: robots per reply; 0: the server's default (50).
        """
        view = pb.LIST_VIEW_FULL if full else pb.LIST_VIEW_SUMMARY
        return self._all_pages(self._robots.ListRobots,
                               pb.ListRobotsRequest(page_size=page_size, view=view), "robots")

    def get_robot(self, robot_id: str) -> pb.Robot:
        """A registered robot, in full."""
        return self._call(self._robots.GetRobot, pb.GetRobotRequest(robot_id=robot_id))

    def delete_robot(self, robot_id: str) -> None:
        """Deletes a robot; plans already running keep it."""
        self._call(self._robots.DeleteRobot, pb.DeleteRobotRequest(robot_id=robot_id))

    def list_scenes(self, *, full: bool = False, page_size: int = 0) -> list[pb.Scene]:
        """Every stored scene, page by page.

        Args:
            full: with their objects; False: summaries (id, version, frame,
                object_count), which keep the replies small.
            page_size: scenes per reply; 0: the server's default (50).
        """
        view = pb.LIST_VIEW_FULL if full else pb.LIST_VIEW_SUMMARY
        return self._all_pages(self._scenes.ListScenes,
                               pb.ListScenesRequest(page_size=page_size, view=view), "scenes")

    def get_scene(self, scene_id: str) -> pb.Scene:
        """A stored scene with its objects, at its current version."""
        return self._call(self._scenes.GetScene, pb.GetSceneRequest(scene_id=scene_id))

    def delete_scene(self, scene_id: str) -> None:
        """Deletes a stored scene."""
        self._call(self._scenes.DeleteScene, pb.DeleteSceneRequest(scene_id=scene_id))

    def cancel_plan(self, request_id: str) -> int:
        """Stops this client's plans in flight with `request_id` (every
        Progress of plan_stream carries it). Each still ends with its best
        result so far, termination "CANCELLED". Returns how many were
        stopped; none in flight raises NOT_FOUND / UNKNOWN_PLAN."""
        response = self._call(self._planner.CancelPlan,
                              pb.CancelPlanRequest(request_id=request_id))
        return response.stopped_count

    def plan(self, robot: Robot | str, group: str, start: JointValues,
             goal: JointValues | PoseGoal, *, scene: SceneRef | Scene | None = None,
             fixed_joints: Mapping[str, float] | None = None,
             options: PlanOptions | None = None, request_id: str = "") -> PlanResult:
        """Plans a collision-free, timed motion of `group` from `start` to `goal`.

        Args:
            robot: a registered Robot or its id.
            group: the SRDF planning group that moves.
            start: the group's start configuration (by name, or in the
                group's DOF order: robot.groups[group]).
            goal: the group's goal configuration, or a PoseGoal.
            scene: a stored scene (create_scene), a Scene sent with this
                request only, or None for no obstacles.
            fixed_joints: values of joints outside the group (others keep
                the model's default).
            options: PlanOptions; None: the server's defaults.
            request_id: echoed in logs and the result; "": the server makes one.

        Returns:
            The result, also when the plan did not converge (see
            PlanResult.success and termination).
        """
        return self.plan_proto(plan_request(robot, group, start, goal, scene=scene,
                                            fixed_joints=fixed_joints, options=options,
                                            request_id=request_id))

    def plan_proto(self, request: pb.PlanRequest) -> PlanResult:
        """plan() for a trajopt.v1.PlanRequest built by hand (plan_request)."""
        response = self._call(self._planner.Plan, request)
        return PlanResult.from_proto(response.result, response.request_id)

    def plan_stream(self, robot: Robot | str, group: str, start: JointValues,
                    goal: JointValues | PoseGoal, *, scene: SceneRef | Scene | None = None,
                    fixed_joints: Mapping[str, float] | None = None,
                    options: PlanOptions | None = None, request_id: str = "",
                    progress_bar: bool = False) -> Iterator[Progress | PlanResult]:
        """plan(), yielding a Progress per SCO iteration as the server runs it,
        then the PlanResult last. The call starts at the first next(); leaving
        the loop early (break) cancels the plan on the server.

        Args:
            progress_bar: draw a tqdm bar on stderr (needs tqdm,
                python3-tqdm), as long as options.max_iterations when set.
            Others: as plan().
        """
        return self.plan_stream_proto(
            plan_request(robot, group, start, goal, scene=scene, fixed_joints=fixed_joints,
                         options=options, request_id=request_id),
            progress_bar=progress_bar)

    def plan_stream_proto(self, request: pb.PlanRequest,
                          progress_bar: bool = False) -> Iterator[Progress | PlanResult]:
        """plan_stream() for a trajopt.v1.PlanRequest built by hand."""
        bar = (_progress_bar(request.sco.max_iterations.value
                             if request.sco.HasField("max_iterations") else None)
               if progress_bar else None)
        call = self._planner.PlanStream(request, timeout=self._timeout_s)
        results = 0
        try:
            for event in call:
                if event.HasField("progress"):
                    progress = Progress.from_proto(event.progress, event.request_id)
                    if bar is not None:
                        bar.set_postfix(merit=f"{progress.merit:.4g}",
                                        violation=f"{progress.max_violation:.2g}",
                                        refresh=False)
                        bar.update(1)
                    yield progress
                elif event.HasField("result"):
                    results += 1
                    yield PlanResult.from_proto(event.result, event.request_id)
        except grpc.RpcError as error:
            raise TrajoptError.from_rpc_error(error) from error
        finally:
            call.cancel()  # a no-op once the stream has ended
            if bar is not None:
                bar.close()
        if results != 1:
            raise TrajoptError(grpc.StatusCode.INTERNAL, "STREAM_PROTOCOL_ERROR",
                               f"the stream ended with {results} results; expected exactly one")


    # ------------------------------------------------------------- cells

    def create_cell(self, robots: Sequence[CellRobot], scene: Scene | None = None,
                    cell_id: str = "") -> CellRef:
        """Creates a cell: robots sharing one workspace among the static
        obstacles of `scene` (cell frame), at revision 1.

        Args:
            robots: the robots, each registered first (register_robot).
            scene: the static obstacles; None: none.
            cell_id: the id to store it under; "": the server picks one.
        """
        cell = pb.Cell(cell_id=cell_id)
        for robot in robots:
            wire = cell.robots.add(name=robot.name, robot_id=robot.robot.robot_id
                                   if isinstance(robot.robot, Robot) else robot.robot)
            wire.base_pose.CopyFrom(robot.base_pose.to_proto())
            if robot.start:
                _set_joints(robot.start, wire.start)
        if scene is not None:
            cell.objects.extend(scene.to_proto().objects)
        created = self._call(self._cells.CreateCell, pb.CreateCellRequest(cell=cell))
        return CellRef(created.cell_id, created.revision)

    def get_cell(self, cell_id: str) -> pb.Cell:
        """The cell as the server keeps it: robots, objects, and every
        committed motion in commit order, at its current revision."""
        return self._call(self._cells.GetCell, pb.GetCellRequest(cell_id=cell_id))

    def delete_cell(self, cell_id: str) -> None:
        """Deletes the cell and its committed motions."""
        self._call(self._cells.DeleteCell, pb.DeleteCellRequest(cell_id=cell_id))

    def commit_motion(self, cell: CellRef, robot: str, start_time_s: float,
                      joint_names: Sequence[str], times_s: Sequence[float],
                      positions: Sequence[Sequence[float]] | np.ndarray) -> CellRef:
        """Commits a timed motion of one robot if the cell is still at
        cell.revision (else TrajoptError ABORTED / CELL_REVISION_STALE) and it
        touches nothing at any time (else FAILED_PRECONDITION / COLLISION).

        Args:
            cell: the cell at the revision the motion was made for.
            robot: the cell robot's name.
            start_time_s: when the motion begins, in cell time.
            joint_names, times_s, positions: the points, times relative to
                start_time_s from 0, linear in joint space between them.

        Returns:
            The cell at its new revision.
        """
        motion = pb.TimedMotion(robot=robot)
        motion.start_time.FromNanoseconds(round(start_time_s * 1e9))
        motion.trajectory.joint_names.extend(joint_names)
        for t, q in zip(times_s, np.asarray(positions, float)):
            point = motion.trajectory.points.add()
            point.positions.extend(float(v) for v in q)
            point.time_from_start.FromNanoseconds(round(float(t) * 1e9))
        response = self._call(self._cells.CommitMotion, pb.CommitMotionRequest(
            cell_id=cell.cell_id, expected_revision=cell.revision, motion=motion))
        return CellRef(cell.cell_id, response.revision)

    def plan_in_cell(self, cell: CellRef | str, robot: str, group: str,
                     goal: JointValues | PoseGoal, start_time_s: float, *,
                     end_by_s: float | None = None, commit: bool = False,
                     options: PlanOptions | None = None, request_id: str = "") -> CellPlan:
        """Plans a motion of one robot of a cell that avoids the obstacles
        and every other robot where its committed motions have it, at the
        same time, its rest at the goal included; with `commit`, commits it
        in the same call (conditioned on the revision planned against).

        Args:
            cell: a CellRef (its revision must still be current), or a cell
                id (the current revision).
            robot: the cell robot's name; it starts from where the cell has
                it at start_time_s.
            group, goal, options, request_id: as plan().
            start_time_s: when the motion begins, in cell time.
            end_by_s: when set, the motion must end by then.
        """
        request = plan_request("", group, [], goal, options=options)
        request.ClearField("start")
        wire = pb.PlanInCellRequest(request_id=request_id, robot=robot, commit=commit)
        if isinstance(cell, CellRef):
            wire.cell_id, wire.expected_revision = cell.cell_id, cell.revision
        else:
            wire.cell_id = cell
        wire.plan.CopyFrom(request)
        wire.start_time.FromNanoseconds(round(start_time_s * 1e9))
        if end_by_s is not None:
            wire.end_by.FromNanoseconds(round(end_by_s * 1e9))
        response = self._call(self._cells.PlanInCell, wire)
        return CellPlan(PlanResult.from_proto(response.result, response.request_id),
                        _duration_s(response.start_time), response.revision,
                        response.committed_revision)

    def plan_needles(self, targets: Sequence[NeedleTarget | Vector], *, kind: str = "single",
                     method: str = "shooting", scene: SceneRef | Scene | str | None = None,
                     entry: EntryBox | None = None, options: NeedleOptions | None = None,
                     seed: int = 0, request_id: str = "") -> NeedlePlan:
        """Plans steerable needles or a brachytherapy channel layout (the
        paper's Sec. VIII) by sequential convex optimization over SE(3).

        Args:
            targets: a NeedleTarget, or a centre (m), per needle or channel.
            kind: "single" (one needle, one target), "sequential" (one needle
                per target, each avoiding those before it) or "channels"
                (planned jointly, each from its target to the entry box).
            method: "shooting" or "collocation".
            scene: "pelvis" or "implant" (the built-in scenes, whose entry
                box is the default `entry`), a stored scene, a Scene sent
                with this request only, or None for no obstacles.
            entry: where needles enter, or channels end; None: the built-in
                scene's.
            options: NeedleOptions; None: the paper's values for the kind.
            seed: seeds the perturbed re-initializations (0: 1).
            request_id: echoed in logs and the result; "": the server makes one.

        Returns:
            The curves (numpy arrays) with their metrics and the independent
            check's collision_free, also when the plan did not succeed
            (NeedlePlan.success).
        """
        return self.plan_needles_proto(needle_request(
            targets, kind=kind, method=method, scene=scene, entry=entry, options=options,
            seed=seed, request_id=request_id))

    def plan_needles_proto(self, request: npb.PlanNeedlesRequest) -> NeedlePlan:
        """plan_needles() for a trajopt.v1.PlanNeedlesRequest built by hand."""
        return NeedlePlan.from_proto(self._call(self._needles.PlanNeedles, request))

    def plan_walk(self, robot: Robot | str, group: str, start: JointValues,
                  phases: Sequence[WalkPhase], *, scene: SceneRef | Scene | None = None,
                  fixed_joints: Mapping[str, float] | None = None,
                  options: PlanOptions | None = None, stability_margin_m: float | None = None,
                  nominal_posture: Mapping[str, float] | None = None, posture_coeff: float = 0.0,
                  request_id: str = "") -> WalkPlan:
        """Plans a statically stable multi-phase motion of a humanoid (the
        paper's Sec. VII-A): each phase holds its support links where it
        starts them, keeps the centre of mass over them and reaches its
        targets, from where the last phase ended; each is timed from rest
        to rest and the walk comes back as one timed trajectory.

        Args:
            robot: a registered Robot (base_joint_type="floating") or its id.
            group: the SRDF group that moves, with the base's joints.
            start: the first phase's configuration; it must stand.
            phases: WalkPhase, in order (at most 256).
            scene, fixed_joints, options: as for plan(); options.num_steps
                is per phase, options.time_limit_s bounds each phase.
            stability_margin_m: how far inside the support polygon the
                centre of mass stays (None: 0.02).
            nominal_posture, posture_coeff: posture_coeff * the squared
                distance of the named joints from these values at every
                waypoint (keeps knees bent).
            request_id: echoed in logs and the result; "": the server makes one.

        Returns:
            A WalkPlan with numpy arrays; a phase that fails is
            success=False, not an exception (planning stops after it).
        """
        plan = plan_request(robot, group, start, start, scene=scene, fixed_joints=fixed_joints,
                            options=options, request_id=request_id)
        return self.plan_walk_proto(walk_request(
            plan, phases, stability_margin_m=stability_margin_m,
            nominal_posture=nominal_posture, posture_coeff=posture_coeff))

    def plan_walk_proto(self, request: hpb.PlanWalkRequest) -> WalkPlan:
        """plan_walk() for a trajopt.v1.PlanWalkRequest built by hand."""
        return WalkPlan.from_proto(self._call(self._walks.PlanWalk, request))


def _progress_bar(total: int | None) -> Any:
    try:
        from tqdm import tqdm
    except ImportError as error:
        raise TrajoptError(grpc.StatusCode.FAILED_PRECONDITION, "TQDM_NOT_INSTALLED",
                           "progress_bar=True needs tqdm (Debian: python3-tqdm; pip: "
                           "trajopt-client[progress])", "progress_bar") from error
    return tqdm(total=total, desc="plan", unit="it")
