"""Steerable needles and brachytherapy channel layouts (trajopt/v1/needle.proto,
the paper's Sec. VIII): the request Client.plan_needles sends and the curves
it returns as numpy arrays."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from trajopt_client._stubs import needle_pb2 as npb
from trajopt_client._stubs import trajopt_pb2 as pb
from trajopt_client.results import _seconds
from trajopt_client.scene import Scene, SceneRef

Vector = tuple[float, float, float]

KINDS = {"single": npb.NEEDLE_PROBLEM_KIND_SINGLE_NEEDLE,
         "sequential": npb.NEEDLE_PROBLEM_KIND_SEQUENTIAL_NEEDLES,
         "channels": npb.NEEDLE_PROBLEM_KIND_CHANNEL_LAYOUT}
METHODS = {"shooting": npb.NEEDLE_METHOD_SHOOTING, "collocation": npb.NEEDLE_METHOD_COLLOCATION}
BUILTIN_SCENES = {"pelvis": npb.BUILTIN_NEEDLE_SCENE_PELVIS,
                  "implant": npb.BUILTIN_NEEDLE_SCENE_IMPLANT}


@dataclass(frozen=True)
class NeedleTarget:
    """A sphere a needle ends in, or a channel starts from (m). For channels,
    `arrival_direction` is the direction the catheter moves in as it
    arrives (None: any)."""

    center_m: Vector
    radius_m: float = 0.0  # 0: 2.5 mm for needles, 1 mm for channels
    arrival_direction: Vector | None = None


@dataclass(frozen=True)
class EntryBox:
    """Where needles enter, or channels end: an axis-aligned box (m)."""

    center_m: Vector
    size_m: Vector


@dataclass(frozen=True)
class NeedleOptions:
    """None keeps the paper's value for the problem kind (needle.proto)."""

    num_steps: int | None = None
    max_curvature_per_m: float | None = None
    max_total_curvature_rad: float | None = None
    min_step_m: float | None = None
    max_step_m: float | None = None
    radius_m: float | None = None
    safety_margin_m: float | None = None
    check_distance_m: float | None = None
    length_weight: float | None = None
    twist_weight: float | None = None
    clearance_weight: float | None = None
    max_attempts: int | None = None


@dataclass(frozen=True)
class NeedleCurve:
    """One planned needle or channel: the rollout of its controls."""

    positions: np.ndarray      # (T + 1, 3) m, X_0 .. X_T
    orientations: np.ndarray   # (T + 1, 4) quaternions x, y, z, w; z is the direction of motion
    step_m: float              # Delta, every step's length
    twist_rad: np.ndarray      # (T,) phi_t
    curvature_per_m: np.ndarray  # (T,) kappa_t
    path_length_m: float
    twist_cost: float          # sum phi_t^2
    total_curvature_rad: float
    clearance_m: float         # certified by the independent FCL check
    nearest: str               # what the clearance is to
    collision_free: bool
    success: bool

    @staticmethod
    def from_proto(curve: npb.NeedleCurve) -> NeedleCurve:
        return NeedleCurve(
            positions=np.array([[p.position_m.x, p.position_m.y, p.position_m.z]
                                for p in curve.poses]).reshape(-1, 3),
            orientations=np.array([[p.orientation.x, p.orientation.y, p.orientation.z,
                                    p.orientation.w] for p in curve.poses]).reshape(-1, 4),
            step_m=curve.step_m, twist_rad=np.array(curve.twist_rad),
            curvature_per_m=np.array(curve.curvature_per_m), path_length_m=curve.path_length_m,
            twist_cost=curve.twist_cost, total_curvature_rad=curve.total_curvature_rad,
            clearance_m=curve.clearance_m, nearest=curve.nearest,
            collision_free=curve.collision_free, success=curve.success)


@dataclass(frozen=True)
class NeedlePlan:
    """The answer of Client.plan_needles; not succeeding is data, not an error."""

    request_id: str
    curves: list[NeedleCurve]
    success: bool
    attempt_count: int
    termination: str  # "CONVERGED", "TIME_LIMIT", ...
    iteration_count: int
    plan_time_s: float
    message: str = ""
    proto: npb.PlanNeedlesResponse = field(default_factory=npb.PlanNeedlesResponse, repr=False)

    @staticmethod
    def from_proto(response: npb.PlanNeedlesResponse) -> NeedlePlan:
        termination = pb.Termination.Name(response.termination).removeprefix("TERMINATION_")
        return NeedlePlan(request_id=response.request_id,
                          curves=[NeedleCurve.from_proto(c) for c in response.curves],
                          success=response.success, attempt_count=response.attempt_count,
                          termination=termination, iteration_count=response.iteration_count,
                          plan_time_s=_seconds(response.timings.plan_time),
                          message=response.message, proto=response)


def _set(v: Sequence[float], out: object) -> None:
    out.x, out.y, out.z = (float(c) for c in v)  # type: ignore[attr-defined]


def needle_request(targets: Sequence[NeedleTarget | Vector], *, kind: str = "single",
                   method: str = "shooting", scene: SceneRef | Scene | str | None = None,
                   entry: EntryBox | None = None, options: NeedleOptions | None = None,
                   seed: int = 0, request_id: str = "") -> npb.PlanNeedlesRequest:
    """The trajopt.v1.PlanNeedlesRequest Client.plan_needles sends (see there)."""
    if kind not in KINDS:
        raise ValueError(f"kind {kind!r}: one of {', '.join(KINDS)}")
    if method not in METHODS:
        raise ValueError(f"method {method!r}: one of {', '.join(METHODS)}")
    request = npb.PlanNeedlesRequest(request_id=request_id, kind=KINDS[kind],
                                     method=METHODS[method], seed=seed)
    if isinstance(scene, str):
        if scene not in BUILTIN_SCENES:
            raise ValueError(f"scene {scene!r}: one of {', '.join(BUILTIN_SCENES)}")
        request.builtin_scene = BUILTIN_SCENES[scene]
    elif isinstance(scene, SceneRef):
        request.scene.CopyFrom(scene.to_proto())
    elif isinstance(scene, Scene):
        request.inline_scene.CopyFrom(scene.to_proto())
    if entry is not None:
        _set(entry.center_m, request.entry.center_m)
        _set(entry.size_m, request.entry.size_m)
    for t in targets:
        target = t if isinstance(t, NeedleTarget) else NeedleTarget(tuple(t))  # type: ignore[arg-type]
        out = request.targets.add(radius_m=target.radius_m)
        _set(target.center_m, out.center_m)
        if target.arrival_direction is not None:
            _set(target.arrival_direction, out.arrival_direction)
    for name, value in vars(options or NeedleOptions()).items():
        if value is not None:
            getattr(request.options, name).value = value
    return request
