"""Scenes: obstacles as Python shapes, or read from a MoveIt PlanningScene YAML.

Every shape is one obstacle of the scene with its id and its pose X_WO (the
object's frame in the world; the shape is centred at that frame's origin,
cylinders and capsules along its z axis). Lengths are metres.

    scene = Scene([Box("table", size_m=(1.2, 1.4, 0.04), pose=Pose((0.35, 0, -0.04))),
                   Sphere("ball", radius_m=0.05, pose=Pose((0.5, 0.2, 0.3)))])
    scene = Scene.from_moveit_yaml("models/demo_arm/scene.yaml")
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import grpc
import numpy as np
import yaml

from trajopt_client._files import PathLike, decode_text, read_file
from trajopt_client._stubs import trajopt_pb2 as pb
from trajopt_client.errors import TrajoptError


@dataclass(frozen=True)
class Pose:
    """X_AB: the position of B's origin in A (m) and the unit quaternion
    (x, y, z, w) rotating B's axes into A's."""

    position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    def __matmul__(self, other: Pose) -> Pose:
        """X_AC = X_AB @ X_BC."""
        x1, y1, z1, w1 = self.orientation_xyzw
        x2, y2, z2, w2 = other.orientation_xyzw
        q = (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
             w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
             w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
             w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)
        p = np.asarray(self.position_m) + self.rotation() @ np.asarray(other.position_m)
        return Pose(tuple(float(v) for v in p), q)  # type: ignore[arg-type]

    def rotation(self) -> np.ndarray:
        """The 3x3 rotation matrix R_AB."""
        x, y, z, w = self.orientation_xyzw
        return np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])

    def to_proto(self) -> pb.Pose:
        """The wire form."""
        out = pb.Pose()
        out.position_m.x, out.position_m.y, out.position_m.z = self.position_m
        (out.orientation.x, out.orientation.y, out.orientation.z,
         out.orientation.w) = self.orientation_xyzw
        return out


@dataclass(frozen=True)
class Box:
    """A box of full side lengths size_m (x, y, z) in its own frame."""

    id: str
    size_m: tuple[float, float, float]
    pose: Pose = field(default_factory=Pose)


@dataclass(frozen=True)
class Sphere:
    """A sphere."""

    id: str
    radius_m: float
    pose: Pose = field(default_factory=Pose)


@dataclass(frozen=True)
class Cylinder:
    """A cylinder along its frame's z axis, length_m long."""

    id: str
    radius_m: float
    length_m: float
    pose: Pose = field(default_factory=Pose)


@dataclass(frozen=True)
class Capsule:
    """A capsule along its frame's z axis; length_m excludes the two caps."""

    id: str
    radius_m: float
    length_m: float
    pose: Pose = field(default_factory=Pose)


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh: vertices_m (n, 3) in its own frame, triangles (m, 3)
    indices into them. The optimizer avoids its convex hull, the validator
    checks the triangles."""

    id: str
    vertices_m: np.ndarray
    triangles: np.ndarray
    pose: Pose = field(default_factory=Pose)


Shape = Union[Box, Sphere, Cylinder, Capsule, Mesh]


def _object_to_proto(shape: Shape) -> pb.SceneObject:
    out = pb.SceneObject(id=shape.id, pose=shape.pose.to_proto())
    if isinstance(shape, Box):
        out.box.size_m.x, out.box.size_m.y, out.box.size_m.z = shape.size_m
    elif isinstance(shape, Sphere):
        out.sphere.radius_m = shape.radius_m
    elif isinstance(shape, Cylinder):
        out.cylinder.radius_m, out.cylinder.length_m = shape.radius_m, shape.length_m
    elif isinstance(shape, Capsule):
        out.capsule.radius_m, out.capsule.length_m = shape.radius_m, shape.length_m
    elif isinstance(shape, Mesh):
        out.triangle_mesh.vertices_m.extend(np.asarray(shape.vertices_m, float).ravel())
        out.triangle_mesh.triangle_vertex_indices.extend(
            int(i) for i in np.asarray(shape.triangles).ravel())
    else:
        raise TypeError(f"not a scene shape: {shape!r}")
    return out


@dataclass(frozen=True)
class Scene:
    """Obstacles in the world frame."""

    objects: Sequence[Shape] = ()

    def to_proto(self) -> pb.Scene:
        """The wire form (no id, no version: the server assigns them)."""
        return pb.Scene(objects=[_object_to_proto(o) for o in self.objects])

    @staticmethod
    def from_moveit_yaml(path: PathLike) -> Scene:
        """Reads a MoveIt PlanningScene YAML file (see parse_moveit_yaml)."""
        source = Path(path).name
        text = decode_text(read_file(path, "scene"), source, "MOVEIT_YAML_PARSE_ERROR", None)
        return Scene.parse_moveit_yaml(text, source)

    @staticmethod
    def parse_moveit_yaml(text: str, source: str = "<yaml>") -> Scene:
        """A MoveIt PlanningScene, read as the server's CLI reads it
        (engine/io/moveit_yaml.h): each world.collision_objects[] entry
        becomes one obstacle per primitive (box: full side lengths [x, y, z];
        cylinder: [height, radius]; sphere: [radius]) and per mesh
        (shape_msgs/Mesh), posed by the object's `pose` (identity when absent)
        times primitive_poses[k] / mesh_poses[k] (position [x, y, z],
        orientation [x, y, z, w]). Ids: "<id>" for an object with a single
        shape, else "<id>/<k>" (primitives first, then meshes). Robot-side
        fields (robot_state, allowed_collision_matrix, ...) are passed over;
        fields that would change the obstacles and are not supported are
        rejected by name.

        Raises:
            TrajoptError: INVALID_ARGUMENT, MOVEIT_YAML_PARSE_ERROR (not YAML)
                or MOVEIT_YAML_INVALID_FIELD with `field` the YAML path
                ("world.collision_objects[3].primitives[0].dimensions").
        """
        try:
            document = yaml.safe_load(text)
        except yaml.YAMLError as error:
            raise TrajoptError(grpc.StatusCode.INVALID_ARGUMENT, "MOVEIT_YAML_PARSE_ERROR",
                               f"{source}: {error}") from None
        if not isinstance(document, dict):
            raise TrajoptError(grpc.StatusCode.INVALID_ARGUMENT, "MOVEIT_YAML_PARSE_ERROR",
                               f"{source}: expected a YAML map at the top")
        root = _Field(document, "", source)
        root.check_keys({"name", "robot_state", "robot_model_name", "fixed_frame_transforms",
                         "allowed_collision_matrix", "link_padding", "link_scale",
                         "object_colors", "world", "is_diff"})
        objects: list[Shape] = []
        world = root.child("world")
        if world.present:
            world.check_keys({"collision_objects"})
            entries = world.child("collision_objects")
            if entries.present:
                for i in range(entries.sequence_size()):
                    objects.extend(_collision_object(entries.element(i)))
        return Scene(objects)


@dataclass(frozen=True)
class SceneRef:
    """A scene stored on the server (Client.create_scene): plan(scene=ref)
    plans in exactly this version of it (ABORTED / SCENE_VERSION_STALE once
    it was updated)."""

    scene_id: str
    version: int
    object_ids: tuple[str, ...] = ()  # as the server stored them

    def to_proto(self) -> pb.SceneRef:
        """The wire form."""
        return pb.SceneRef(scene_id=self.scene_id, version=self.version)


class _Field:
    """A YAML node with its path from the document root, so every error says
    where it is."""

    _ABSENT = object()

    def __init__(self, node: Any, path: str, source: str) -> None:
        self.node, self.path, self.source = node, path, source

    @property
    def present(self) -> bool:
        return self.node is not _Field._ABSENT and self.node is not None

    def error(self, what: str) -> TrajoptError:
        return TrajoptError(grpc.StatusCode.INVALID_ARGUMENT, "MOVEIT_YAML_INVALID_FIELD",
                            f"{self.source}: {self.path}: {what}", self.path)

    def child(self, key: str) -> _Field:
        path = f"{self.path}.{key}" if self.path else key
        node = self.node.get(key, _Field._ABSENT) if isinstance(self.node, dict) else _Field._ABSENT
        return _Field(node, path, self.source)

    def element(self, i: int) -> _Field:
        return _Field(self.node[i], f"{self.path}[{i}]", self.source)

    def required(self, key: str) -> _Field:
        child = self.child(key)
        if not child.present:
            raise child.error("missing")
        return child

    def check_keys(self, known: set[str]) -> None:
        if not isinstance(self.node, dict):
            raise self.error("expected a map")
        for key in self.node:
            if key not in known:
                raise self.child(str(key)).error("unsupported field")

    def sequence_size(self) -> int:
        if not isinstance(self.node, list):
            raise self.error("expected a list")
        return len(self.node)

    def number(self) -> float:
        value = self.node
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise self.error("expected a finite number")
        return float(value)

    def numbers(self, expected: int) -> list[float]:
        if not isinstance(self.node, list) or len(self.node) != expected:
            raise self.error(f"expected {expected} numbers")
        try:
            return [self.element(i).number() for i in range(expected)]
        except TrajoptError:
            raise self.error(f"expected {expected} numbers") from None

    def string(self) -> str:
        if isinstance(self.node, (dict, list)) or not self.present:
            raise self.error("expected a string")
        return str(self.node)

    def empty_or_absent(self) -> bool:
        return not self.present or (isinstance(self.node, (list, dict)) and not self.node)


def _pose(field_: _Field) -> Pose:
    """geometry_msgs/Pose: position [x, y, z], orientation [x, y, z, w]."""
    field_.check_keys({"position", "orientation"})
    p = field_.required("position").numbers(3)
    orientation = field_.required("orientation")
    q = np.array(orientation.numbers(4))
    norm = float(np.linalg.norm(q))
    # MoveIt writes unit quaternions to ~16 digits; anything far from unit is
    # a broken file rather than rounding.
    if abs(norm - 1.0) > 1e-3:
        raise orientation.error(f"quaternion norm is {norm}, expected 1")
    return Pose((p[0], p[1], p[2]), tuple(float(v) for v in q / norm))  # type: ignore[arg-type]


def _primitive(field_: _Field, id_: str, X_WO: Pose) -> Shape:
    """shape_msgs/SolidPrimitive: type (name or the message's enum number)
    and dimensions in the message's order."""
    field_.check_keys({"type", "dimensions"})
    type_field = field_.required("type")
    dims = field_.required("dimensions")
    kind = type_field.string()
    if kind in ("box", "1"):
        x, y, z = dims.numbers(3)
        return Box(id_, (x, y, z), X_WO)
    if kind in ("sphere", "2"):
        (radius,) = dims.numbers(1)
        return Sphere(id_, radius, X_WO)
    if kind in ("cylinder", "3"):
        height, radius = dims.numbers(2)
        return Cylinder(id_, radius, height, X_WO)
    raise type_field.error(f"unsupported primitive type '{kind}' (box, sphere, cylinder)")


def _mesh(field_: _Field, id_: str, X_WO: Pose) -> Mesh:
    """shape_msgs/Mesh: vertices[] {x, y, z}, triangles[] {vertex_indices}."""
    field_.check_keys({"vertices", "triangles"})
    vertices_field = field_.required("vertices")
    triangles_field = field_.required("triangles")
    vertices = []
    for i in range(vertices_field.sequence_size()):
        vertex = vertices_field.element(i)
        vertex.check_keys({"x", "y", "z"})
        vertices.append([vertex.required(axis).number() for axis in "xyz"])
    triangles = []
    for i in range(triangles_field.sequence_size()):
        triangle = triangles_field.element(i)
        triangle.check_keys({"vertex_indices"})
        indices_field = triangle.required("vertex_indices")
        indices = indices_field.numbers(3)
        for index in indices:
            if index < 0 or index >= len(vertices) or index != math.floor(index):
                raise indices_field.error(
                    f"vertex index {index:g} is not one of the {len(vertices)} vertices")
        triangles.append([int(index) for index in indices])
    return Mesh(id_, np.array(vertices, float).reshape(-1, 3),
                np.array(triangles, np.uint32).reshape(-1, 3), X_WO)


def _collision_object(entry: _Field) -> Iterable[Shape]:
    """The obstacles of one world.collision_objects[] entry."""
    entry.check_keys({"id", "pose", "primitives", "primitive_poses", "meshes", "mesh_poses"})
    id_field = entry.required("id")
    id_ = id_field.string()
    if not id_:
        raise id_field.error("empty id")
    pose_field = entry.child("pose")
    X_WB = _pose(pose_field) if pose_field.present else Pose()
    parts = []
    for shapes_key, poses_key in (("primitives", "primitive_poses"), ("meshes", "mesh_poses")):
        shapes, poses = entry.child(shapes_key), entry.child(poses_key)
        if shapes.empty_or_absent() and poses.empty_or_absent():
            continue
        shape_count, pose_count = shapes.sequence_size(), poses.sequence_size()
        if pose_count != shape_count:
            raise poses.error(f"{pose_count} poses for {shape_count} {shapes_key}")
        for k in range(shape_count):
            parts.append((shapes_key, shapes.element(k), poses.element(k)))
    if not parts:
        raise entry.error(f"object '{id_}' has no primitives or meshes")
    out: list[Shape] = []
    for k, (kind, shape, pose) in enumerate(parts):
        part_id = id_ if len(parts) == 1 else f"{id_}/{k}"
        X_WO = X_WB @ _pose(pose)
        out.append(_primitive(shape, part_id, X_WO) if kind == "primitives"
                   else _mesh(shape, part_id, X_WO))
    return out
