"""Client.plan_needles against a real trajopt-server: a steerable needle in the
built-in pelvis as numpy arrays, and bad inputs as TrajoptError with reason
and field."""

from __future__ import annotations

import grpc
import numpy as np
import pytest

from trajopt_client import (Client, NeedleOptions, NeedlePlan, NeedleTarget, TrajoptError,
                            needle_request)

# A prostate target the engine's tests plan to as well.
TARGET = (0.008, -0.004, 0.10)


def test_plans_a_needle_in_the_pelvis_into_numpy_arrays(client: Client) -> None:
    plan = client.plan_needles([TARGET], scene="pelvis", method="collocation", seed=3)
    assert isinstance(plan, NeedlePlan)
    assert plan.success, plan.message
    assert plan.termination != "UNSPECIFIED"
    assert plan.plan_time_s > 0
    (curve,) = plan.curves
    assert curve.collision_free and curve.success
    assert curve.positions.shape == (11, 3)
    assert curve.orientations.shape == (11, 4)
    np.testing.assert_allclose(np.linalg.norm(curve.orientations, axis=1), 1.0, atol=1e-9)
    assert curve.twist_rad.shape == curve.curvature_per_m.shape == (10,)
    np.testing.assert_allclose(curve.curvature_per_m, 12.5, rtol=1e-6)
    assert curve.path_length_m == pytest.approx(10 * curve.step_m)
    assert curve.twist_cost == pytest.approx(float(np.sum(curve.twist_rad ** 2)))
    assert abs(curve.positions[0, 2]) <= 0.0005 + 1e-6  # in the entry box
    assert np.linalg.norm(curve.positions[-1] - TARGET) <= 0.0025 + 1e-6
    assert curve.clearance_m > 0


@pytest.mark.parametrize("kwargs, reason, field", [
    (dict(targets=[TARGET, TARGET]), "TARGET_COUNT_MISMATCH", "targets"),
    (dict(targets=[TARGET], scene=None), "MISSING_ENTRY", "entry"),
    (dict(targets=[NeedleTarget(TARGET, radius_m=-1.0)]), "INVALID_ZONE", "targets[0]"),
    (dict(targets=[TARGET], options=NeedleOptions(num_steps=0)), "INVALID_NEEDLE_OPTION",
     "options.num_steps"),
    (dict(targets=[NeedleTarget(TARGET, arrival_direction=(0.0, 0.0, 1.0))]),
     "DIRECTION_NOT_FOR_NEEDLES", "targets[0].arrival_direction"),
])
def test_bad_needle_requests_name_the_reason_and_field(client: Client, kwargs: dict,
                                                       reason: str, field: str) -> None:
    kwargs.setdefault("scene", "pelvis")
    with pytest.raises(TrajoptError) as caught:
        client.plan_needles(**kwargs)
    assert (caught.value.code, caught.value.reason, caught.value.field) == (
        grpc.StatusCode.INVALID_ARGUMENT, reason, field)


def test_needle_request_refuses_unknown_names_before_sending() -> None:
    with pytest.raises(ValueError, match="kind"):
        needle_request([TARGET], kind="spiral")
    with pytest.raises(ValueError, match="scene"):
        needle_request([TARGET], scene="knee")
