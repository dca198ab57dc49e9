"""Client.plan_walk against a real trajopt-server: the first footstep of the
paper's Fig. 8 walk of the Atlas (../shared/robots/atlas_v3, the request
`trajopt walk --fig8 --phases 2 --print-request` writes) as numpy arrays, a
phase built from the dataclasses, and bad walks as TrajoptError with reason
and field. Skips when ../shared is absent."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import json_format

from support import SOURCE_DIR
from trajopt_client import Client, PlanOptions, Robot, TrajoptError, WalkPhase, WalkPlan
from trajopt_client._stubs import humanoid_pb2 as hpb

SHARED = Path(os.environ.get("TRAJOPT_SHARED_DIR", SOURCE_DIR.parent / "shared"))
ATLAS_URDF = SHARED / "robots/atlas_v3/Atlas/urdf/atlas_convex_hull.relobj.urdf"
ATLAS_SRDF = SOURCE_DIR / "models/atlas/atlas.srdf"
BIN_DIR = Path(os.environ.get("TRAJOPT_BIN_DIR", SOURCE_DIR / "build" / "bin"))

pytestmark = pytest.mark.skipif(not ATLAS_URDF.is_file(), reason=f"{ATLAS_URDF} is absent")


@pytest.fixture(scope="module")
def atlas(client: Client) -> Robot:
    return client.register_robot(ATLAS_URDF, ATLAS_SRDF, base_joint_type="floating")


@pytest.fixture(scope="module")
def footstep(atlas: Robot) -> hpb.PlanWalkRequest:
    done = subprocess.run(
        [str(BIN_DIR / "trajopt"), "walk", "--robot", str(ATLAS_URDF), "--srdf", str(ATLAS_SRDF),
         "--fig8", "--phases", "2", "--print-request"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=120)
    assert done.returncode == 0, done.stdout
    request = json_format.Parse(done.stdout, hpb.PlanWalkRequest())
    request.robot_id = atlas.robot_id
    return request


def test_plans_a_footstep_into_a_timed_trajectory(client: Client,
                                                  footstep: hpb.PlanWalkRequest) -> None:
    plan = client.plan_walk_proto(footstep)
    assert isinstance(plan, WalkPlan)
    assert [p.name for p in plan.phases] == [p.name for p in footstep.phases]
    for phase in plan.phases:
        assert phase.success, f"{phase.name}: {phase.termination} {phase.message}"
        assert phase.hold_error_m <= 1e-3 and phase.min_stability_depth_m >= 0
    assert plan.success
    T = footstep.num_steps
    K = len(footstep.start.positions)
    assert plan.waypoints.shape == (2 * (T - 1) + 1, K)
    n = len(plan.times)
    assert plan.positions.shape == plan.velocities.shape == plan.accelerations.shape == (n, K)
    assert plan.times[0] == 0 and np.all(np.diff(plan.times) > 0)
    assert plan.duration_s == pytest.approx(plan.times[-1])
    assert plan.duration_s == pytest.approx(sum(p.duration_s for p in plan.phases))
    # At rest where every phase starts and where the walk ends.
    for phase in plan.phases:
        assert plan.times[phase.first_point] == pytest.approx(phase.start_time_s)
        np.testing.assert_array_equal(plan.velocities[phase.first_point], 0)
        np.testing.assert_allclose(plan.positions[phase.first_point],
                                   plan.waypoints[phase.first_waypoint], atol=1e-9)
    np.testing.assert_array_equal(plan.velocities[-1], 0)
    assert np.max(np.abs(plan.accelerations)) <= 1.0 + 1e-3  # the default 1 rad/s^2


def test_plan_walk_sends_the_phases_it_is_given(client: Client, atlas: Robot,
                                                footstep: hpb.PlanWalkRequest) -> None:
    start = dict(zip(footstep.start.joint_names, footstep.start.positions))
    posture = dict(zip(footstep.nominal_posture.joint_names, footstep.nominal_posture.positions))
    shift = footstep.phases[0]
    plan = client.plan_walk(
        atlas, footstep.group, start,
        [WalkPhase(support_links=list(shift.support_links), name=shift.name,
                   final_support_links=list(shift.final_support_links))],
        options=PlanOptions(num_steps=footstep.num_steps), nominal_posture=posture,
        posture_coeff=footstep.posture_coeff, request_id="walk-py")
    assert plan.request_id == "walk-py"
    (phase,) = plan.phases
    assert phase.name == shift.name
    assert phase.iteration_count > 0
    assert np.all(np.diff(plan.times) > 0)
    assert phase.success, f"{phase.termination} {phase.message}"


@pytest.mark.parametrize("phases, reason, field", [
    ([], "NO_PHASES", "phases"),
    ([WalkPhase(support_links=["l_foot", "shoe"])], "UNKNOWN_LINK", "phases[0].support_links"),
    ([WalkPhase(support_links=["l_foot", "r_foot"], final_support_links=["pelvis"])],
     "NO_CONTACT_POINTS", "phases[0].final_support_links"),
])
def test_bad_walks_name_their_field(client: Client, atlas: Robot, footstep: hpb.PlanWalkRequest,
                                    phases: list[WalkPhase], reason: str, field: str) -> None:
    start = dict(zip(footstep.start.joint_names, footstep.start.positions))
    with pytest.raises(TrajoptError) as error:
        client.plan_walk(atlas, footstep.group, start, phases)
    assert error.value.reason == reason
    assert error.value.field == field
