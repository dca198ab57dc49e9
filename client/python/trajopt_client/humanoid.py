"""Statically stable humanoid walks (trajopt/v1/humanoid.proto, the paper's
Sec. VII-A): the request Client.plan_walk sends and the timed walk it returns
as numpy arrays."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from trajopt_client._stubs import humanoid_pb2 as hpb
from trajopt_client._stubs import trajopt_pb2 as pb
from trajopt_client.results import _seconds
from trajopt_client.scene import Pose

Vector = tuple[float, float, float]


@dataclass(frozen=True)
class WalkTarget:
    """A pose of `link` to reach at waypoint `step` of its phase (-1: the
    last); weights None are all ones (rotation weights 0: position only)."""

    link: str
    pose: Pose
    position_weights: Vector | None = None
    rotation_weights: Vector | None = None
    step: int = -1


@dataclass(frozen=True)
class WalkPhase:
    """The links the robot stands on (held where the phase starts them, the
    centre of mass over their contact points), those whose polygon the
    centre of mass ends over as well, and the poses to reach."""

    support_links: Sequence[str]
    name: str = ""
    final_support_links: Sequence[str] = ()
    targets: Sequence[WalkTarget] = ()


@dataclass(frozen=True)
class WalkPhaseResult:
    name: str
    first_waypoint: int  # its start's row in WalkPlan.waypoints
    first_point: int     # its start's row in WalkPlan.positions (at rest)
    success: bool
    collision_free: bool
    within_limits: bool
    hold_error_m: float
    hold_error_rad: float
    min_stability_depth_m: float
    target_error: float
    termination: str  # "CONVERGED", "TIME_LIMIT", ...
    message: str
    iteration_count: int
    start_time_s: float
    duration_s: float
    wall_time_s: float

    @staticmethod
    def from_proto(p: hpb.WalkPhaseResult) -> WalkPhaseResult:
        return WalkPhaseResult(
            name=p.name, first_waypoint=p.first_waypoint, first_point=p.first_point,
            success=p.success, collision_free=p.collision_free, within_limits=p.within_limits,
            hold_error_m=p.hold_error_m, hold_error_rad=p.hold_error_rad,
            min_stability_depth_m=p.min_stability_depth_m, target_error=p.target_error,
            termination=pb.Termination.Name(p.termination).removeprefix("TERMINATION_"),
            message=p.message, iteration_count=p.iteration_count,
            start_time_s=_seconds(p.start_time), duration_s=_seconds(p.duration),
            wall_time_s=_seconds(p.wall_time))


def _rows(points: Sequence[object], attribute: str, width: int) -> np.ndarray:
    return np.array([list(getattr(p, attribute)) for p in points], dtype=float).reshape(-1, width)


@dataclass(frozen=True)
class WalkPlan:
    """The answer of Client.plan_walk; a phase that fails is data, not an error."""

    request_id: str
    joint_names: list[str]
    times: np.ndarray          # (N,) s, strictly increasing
    positions: np.ndarray      # (N, K)
    velocities: np.ndarray     # (N, K), 0 at every phase's first_point and at the end
    accelerations: np.ndarray  # (N, K)
    waypoints: np.ndarray      # (W, K) the optimizer's waypoints
    duration_s: float
    success: bool
    phases: list[WalkPhaseResult]
    plan_time_s: float
    proto: hpb.PlanWalkResponse = field(default_factory=hpb.PlanWalkResponse, repr=False)

    @staticmethod
    def from_proto(response: hpb.PlanWalkResponse) -> WalkPlan:
        points = response.trajectory.points
        K = len(response.trajectory.joint_names)
        return WalkPlan(
            request_id=response.request_id, joint_names=list(response.trajectory.joint_names),
            times=np.array([_seconds(p.time_from_start) for p in points], dtype=float),
            positions=_rows(points, "positions", K), velocities=_rows(points, "velocities", K),
            accelerations=_rows(points, "accelerations", K),
            waypoints=_rows(response.waypoints.points, "positions", K),
            duration_s=_seconds(response.duration), success=response.success,
            phases=[WalkPhaseResult.from_proto(p) for p in response.phases],
            plan_time_s=_seconds(response.timings.total_time), proto=response)


def _set(v: Sequence[float], out: object) -> None:
    out.x, out.y, out.z = (float(c) for c in v)  # type: ignore[attr-defined]


def walk_request(plan: pb.PlanRequest, phases: Sequence[WalkPhase], *,
                 stability_margin_m: float | None = None,
                 nominal_posture: Mapping[str, float] | None = None,
                 posture_coeff: float = 0.0) -> hpb.PlanWalkRequest:
    """The trajopt.v1.PlanWalkRequest Client.plan_walk sends: the shared
    settings of `plan` (client.plan_request's, its goal unused), the phases
    and the posture cost."""
    request = hpb.PlanWalkRequest(request_id=plan.request_id, robot_id=plan.robot_id,
                                  group=plan.group, num_steps=plan.num_steps,
                                  posture_coeff=posture_coeff)
    for name in ("start", "fixed_joints", "costs", "collision", "sco", "timing"):
        getattr(request, name).CopyFrom(getattr(plan, name))
    if plan.HasField("workspace"):
        request.workspace.CopyFrom(plan.workspace)
    if plan.HasField("scene"):
        request.scene.CopyFrom(plan.scene)
    elif plan.HasField("inline_scene"):
        request.inline_scene.CopyFrom(plan.inline_scene)
    for phase in phases:
        out = request.phases.add(name=phase.name, support_links=list(phase.support_links),
                                 final_support_links=list(phase.final_support_links))
        for target in phase.targets:
            t = out.targets.add(link=target.link, step=target.step)
            t.pose.CopyFrom(target.pose.to_proto())
            if target.position_weights is not None:
                _set(target.position_weights, t.position_weights)
            if target.rotation_weights is not None:
                _set(target.rotation_weights, t.rotation_weights)
    if stability_margin_m is not None:
        request.stability_margin_m.value = stability_margin_m
    for joint, value in (nominal_posture or {}).items():
        request.nominal_posture.joint_names.append(joint)
        request.nominal_posture.positions.append(value)
    return request

