"""trajopt_client: the Python client of trajopt-service.

    from trajopt_client import Client, Scene
    client = Client("localhost:50051")
    robot = client.register_robot("demo_arm.urdf", "demo_arm.srdf")
    scene = client.create_scene(Scene.from_moveit_yaml("scene.yaml"))
    result = client.plan(robot, "arm", start=[0.0] * 7, goal=[0.3] * 7, scene=scene)
    result.positions  # (points, joints) numpy array, result.times in s

Every failure is a TrajoptError with the gRPC code, the server's stable
reason and the field at fault. `pb` is the generated trajopt.v1 module, for
what the dataclasses here do not cover.
"""

from trajopt_client._stubs import trajopt_pb2 as pb
from trajopt_client.client import (CellPlan, CellRef, CellRobot, Client, JointValues, PlanOptions,
                                   PoseGoal, plan_request)
from trajopt_client.errors import TrajoptError
from trajopt_client.humanoid import (WalkPhase, WalkPhaseResult, WalkPlan, WalkTarget,
                                     walk_request)
from trajopt_client.meshes import bundle_meshes
from trajopt_client.needles import (EntryBox, NeedleCurve, NeedleOptions, NeedlePlan,
                                    NeedleTarget, needle_request)
from trajopt_client.results import Contact, PlanResult, Progress, Robot, Timings
from trajopt_client.scene import Box, Capsule, Cylinder, Mesh, Pose, Scene, SceneRef, Shape, Sphere

__all__ = [
    "Box", "Capsule", "CellPlan", "CellRef", "CellRobot", "Client", "Contact", "Cylinder", "EntryBox", "JointValues", "Mesh",
    "NeedleCurve", "NeedleOptions", "NeedlePlan", "NeedleTarget", "PlanOptions",
    "PlanResult", "Pose", "PoseGoal", "Progress", "Robot", "Scene", "SceneRef", "Shape",
    "Sphere", "Timings", "TrajoptError", "WalkPhase", "WalkPhaseResult", "WalkPlan", "WalkTarget", "bundle_meshes",
    "needle_request", "pb", "plan_request", "walk_request",
]
