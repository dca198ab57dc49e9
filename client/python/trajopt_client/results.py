"""What the server sends back, as plain dataclasses with numpy arrays.

Units follow the proto: rad (m for prismatic joints), s, rad/s, rad/s^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from google.protobuf.duration_pb2 import Duration

from trajopt_client._stubs import trajopt_pb2 as pb


def _seconds(d: Duration) -> float:
    return d.seconds + d.nanos * 1e-9


def _enum_name(enum: object, value: int, prefix: str) -> str:
    """"CONVERGED" for TERMINATION_CONVERGED."""
    return enum.Name(value).removeprefix(prefix)  # type: ignore[attr-defined]


@dataclass(frozen=True)
class Robot:
    """A registered robot (trajopt.v1.Robot)."""

    robot_id: str  # "sha256:<hex>" of the URDF, SRDF, meshes and base joint type
    name: str  # the URDF's robot name
    base_joint_type: str  # "FIXED", "PLANAR" or "FLOATING"
    joint_names: list[str]  # one per DOF, in configuration order
    lower_limits: np.ndarray  # per DOF; -inf when unbounded
    upper_limits: np.ndarray  # per DOF; +inf when unbounded
    velocity_limits: np.ndarray  # per DOF; +inf when the URDF gives none
    groups: dict[str, list[str]]  # group name -> its DOFs in SRDF order
    link_names: list[str]
    mesh_count: int
    total_size_bytes: int  # URDF + SRDF + meshes as received
    already_registered: bool  # the same inputs were registered before

    @staticmethod
    def from_proto(robot: pb.Robot, already_registered: bool) -> Robot:
        """From the wire form."""
        return Robot(
            robot_id=robot.robot_id,
            name=robot.name,
            base_joint_type=_enum_name(pb.BaseJointType, robot.base_joint_type,
                                       "BASE_JOINT_TYPE_"),
            joint_names=[j.name for j in robot.joints],
            lower_limits=np.array([j.lower_limit for j in robot.joints]),
            upper_limits=np.array([j.upper_limit for j in robot.joints]),
            velocity_limits=np.array([j.velocity_limit for j in robot.joints]),
            groups={g.name: list(g.joint_names) for g in robot.groups},
            link_names=list(robot.link_names),
            mesh_count=robot.mesh_count,
            total_size_bytes=robot.total_size_bytes,
            already_registered=already_registered,
        )


@dataclass(frozen=True)
class Progress:
    """One SCO iteration as plan_stream reports it."""

    iteration: int  # counts from 1 across all penalty rounds
    penalty_round: int  # 0 before the first penalty increase
    merit: float  # objective + penalty * sum of violations
    max_violation: float
    trust_region: float  # box half-width after this iteration
    penalty: float  # mu
    accepted: bool  # the trust-region step was accepted
    elapsed_s: float  # since the optimization started
    request_id: str  # the plan's, as Client.cancel_plan takes it

    @staticmethod
    def from_proto(progress: pb.IterationProgress, request_id: str = "") -> Progress:
        """From the wire form."""
        return Progress(iteration=progress.iteration, penalty_round=progress.penalty_round,
                        merit=progress.merit, max_violation=progress.max_violation,
                        trust_region=progress.trust_region, penalty=progress.penalty,
                        accepted=progress.accepted, elapsed_s=_seconds(progress.elapsed),
                        request_id=request_id)


@dataclass(frozen=True)
class Contact:
    """The first contact the validator found on a plan that is not collision-free."""

    time: float  # waypoint index + fraction of the segment
    link: str
    other: str  # obstacle id or link name
    depth_m: float


@dataclass(frozen=True)
class Timings:
    """Where the server spent a plan's time, in seconds."""

    queue_s: float  # waiting for a worker
    optimize_s: float
    validate_s: float
    timing_s: float  # the time parameterization
    total_s: float  # engine time: optimize + validate + setup


@dataclass(frozen=True)
class PlanResult:
    """A plan: the timed trajectory and how it came about.

    positions, velocities and accelerations are (points, joints) arrays
    whose columns follow joint_names, and times (points,) is each point's
    time from start. A plan that did not converge is still a result: check
    success (collision_free and within_limits and start exact and goal
    reached) and termination.
    """

    request_id: str
    joint_names: list[str]
    times: np.ndarray  # s from start, strictly increasing from 0
    positions: np.ndarray  # rad (m)
    velocities: np.ndarray  # rad/s (m/s)
    accelerations: np.ndarray  # rad/s^2 (m/s^2); one-sided where it jumps
    duration_s: float  # the last of times
    success: bool
    collision_free: bool  # from the independent validator
    within_limits: bool
    first_contact: Contact | None  # set when not collision_free
    goal_error: float  # rad, or m for pose goals
    path_length_rad: float
    termination: str  # "CONVERGED", "ITERATION_LIMIT", "PENALTY_LIMIT", ...
    message: str
    iteration_count: int
    qp_solve_count: int
    init_count: int  # initializations tried
    violations: dict[str, float]  # constraint term -> violation still left
    timings: Timings
    narrowphase_call_count: int
    # The scene planned against: "STORED" (with scene_id and scene_version),
    # "INLINE" or "NONE".
    scene_source: str
    scene_id: str
    scene_version: int

    @staticmethod
    def from_proto(result: pb.PlanResult, request_id: str) -> PlanResult:
        """From the wire form."""
        trajectory = result.trajectory
        dof = len(trajectory.joint_names)

        def matrix(values: str) -> np.ndarray:
            return np.array([list(getattr(p, values)) for p in trajectory.points],
                            float).reshape(-1, dof)

        t = result.timings
        contact = result.first_contact
        return PlanResult(
            request_id=request_id,
            joint_names=list(trajectory.joint_names),
            times=np.array([_seconds(p.time_from_start) for p in trajectory.points]),
            positions=matrix("positions"),
            velocities=matrix("velocities"),
            accelerations=matrix("accelerations"),
            duration_s=_seconds(result.duration),
            success=result.success,
            collision_free=result.collision_free,
            within_limits=result.within_limits,
            first_contact=(Contact(contact.time, contact.link, contact.other, contact.depth_m)
                           if result.HasField("first_contact") else None),
            goal_error=result.goal_error,
            path_length_rad=result.path_length_rad,
            termination=_enum_name(pb.Termination, result.termination, "TERMINATION_"),
            message=result.message,
            iteration_count=result.iteration_count,
            qp_solve_count=result.qp_solve_count,
            init_count=result.init_count,
            violations={v.term: v.value for v in result.violations},
            timings=Timings(queue_s=_seconds(t.queue_time), optimize_s=_seconds(t.optimize_time),
                            validate_s=_seconds(t.validate_time),
                            timing_s=_seconds(t.timing_time), total_s=_seconds(t.total_time)),
            narrowphase_call_count=result.narrowphase_call_count,
            scene_source=_enum_name(pb.SceneSource, result.scene.source, "SCENE_SOURCE_"),
            scene_id=result.scene.scene_id,
            scene_version=result.scene.version,
        )
