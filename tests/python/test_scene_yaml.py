"""MoveIt PlanningScene YAML read as the C++ CLI reads it (engine/io/moveit_yaml.h):
poses composed, ids per shape, and errors that name the YAML path."""

from __future__ import annotations

import grpc
import numpy as np
import pytest
from support import DEMO

from trajopt_client import Box, Cylinder, Mesh, Pose, Scene, Sphere, TrajoptError

QUARTER_TURN_Z = (0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5))


def test_reads_the_demo_scene_as_seven_boxes() -> None:
    scene = Scene.from_moveit_yaml(DEMO / "scene.yaml")
    assert [o.id for o in scene.objects][:2] == ["table", "shelf_left"]
    assert len(scene.objects) == 7 and all(isinstance(o, Box) for o in scene.objects)
    table = scene.objects[0]
    assert table.size_m == (1.2, 1.4, 0.04)
    assert table.pose == Pose((0.35, 0.0, -0.04), (0.0, 0.0, 0.0, 1.0))


def test_composes_the_object_pose_with_each_shape_pose_and_numbers_the_ids() -> None:
    scene = Scene.parse_moveit_yaml("""
world:
  collision_objects:
    - id: cart
      pose: {position: [1, 0, 0], orientation: [0, 0, 0.7071067811865476, 0.7071067811865476]}
      primitives:
        - {type: cylinder, dimensions: [0.4, 0.05]}
        - {type: 2, dimensions: [0.1]}
      primitive_poses:
        - {position: [0.5, 0, 0], orientation: [0, 0, 0, 1]}
        - {position: [0, 0, 1], orientation: [0, 0, 0.7071067811865476, 0.7071067811865476]}
      meshes:
        - vertices: [{x: 0, y: 0, z: 0}, {x: 1, y: 0, z: 0}, {x: 0, y: 1, z: 0}, {x: 0, y: 0, z: 1}]
          triangles: [{vertex_indices: [0, 1, 2]}, {vertex_indices: [0, 1, 3]}]
      mesh_poses:
        - {position: [0, 0, 0], orientation: [0, 0, 0, 1]}
""")
    cylinder, sphere, mesh = scene.objects
    assert [cylinder.id, sphere.id, mesh.id] == ["cart/0", "cart/1", "cart/2"]
    assert isinstance(cylinder, Cylinder)
    assert (cylinder.length_m, cylinder.radius_m) == (0.4, 0.05)  # [height, radius]
    np.testing.assert_allclose(cylinder.pose.position_m, (1.0, 0.5, 0.0), atol=1e-12)
    np.testing.assert_allclose(cylinder.pose.orientation_xyzw, QUARTER_TURN_Z, atol=1e-12)
    assert isinstance(sphere, Sphere) and sphere.radius_m == 0.1
    np.testing.assert_allclose(sphere.pose.position_m, (1.0, 0.0, 1.0), atol=1e-12)
    np.testing.assert_allclose(sphere.pose.orientation_xyzw, (0, 0, 1, 0), atol=1e-12)
    assert isinstance(mesh, Mesh)
    assert mesh.vertices_m.shape == (4, 3) and mesh.triangles.tolist() == [[0, 1, 2], [0, 1, 3]]
    wire = scene.to_proto()
    assert wire.objects[2].triangle_mesh.triangle_vertex_indices == [0, 1, 2, 0, 1, 3]
    assert wire.objects[0].cylinder.length_m == 0.4


@pytest.mark.parametrize("text, field, words", [
    ("world: {collision_objects: [{id: a, primitives: [{type: box, dimensions: [1, 2]}],"
     " primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]}]}",
     "world.collision_objects[0].primitives[0].dimensions", "expected 3 numbers"),
    ("world: {collision_objects: [{id: a, primitives: [{type: cone, dimensions: [1, 2]}],"
     " primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 1]}]}]}",
     "world.collision_objects[0].primitives[0].type", "unsupported primitive type 'cone'"),
    ("world: {collision_objects: [{id: a, primitives: [{type: sphere, dimensions: [1]}],"
     " primitive_poses: [{position: [0, 0, 0], orientation: [0, 0, 0, 2]}]}]}",
     "world.collision_objects[0].primitive_poses[0].orientation", "quaternion norm is 2"),
    ("world: {collision_objects: [{id: a, primitives: [{type: sphere, dimensions: [1]}],"
     " primitive_poses: []}]}",
     "world.collision_objects[0].primitive_poses", "0 poses for 1 primitives"),
    ("world: {octomap: {}}", "world.octomap", "unsupported field"),
    ("world: {collision_objects: [{id: a}]}", "world.collision_objects[0]",
     "object 'a' has no primitives or meshes"),
], ids=["box-dimensions", "cone", "quaternion-norm", "pose-count", "octomap", "no-shapes"])
def test_a_bad_field_is_moveit_yaml_invalid_field_at_its_path(text: str, field: str,
                                                              words: str) -> None:
    with pytest.raises(TrajoptError) as caught:
        Scene.parse_moveit_yaml(text, "bad.yaml")
    error = caught.value
    assert (error.code, error.reason, error.field) == (
        grpc.StatusCode.INVALID_ARGUMENT, "MOVEIT_YAML_INVALID_FIELD", field)
    assert error.message.startswith(f"bad.yaml: {field}: ")
    assert words in error.message


def test_text_that_is_not_a_yaml_map_is_moveit_yaml_parse_error() -> None:
    for text in ("world: [unclosed", "- just\n- a list\n"):
        with pytest.raises(TrajoptError) as caught:
            Scene.parse_moveit_yaml(text)
        assert caught.value.reason == "MOVEIT_YAML_PARSE_ERROR"
