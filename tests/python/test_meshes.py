"""Mesh bundling: package:// resolved through package.xml as ROS does, the C++
client's fallback rules, and the errors when a mesh cannot be had."""

from __future__ import annotations

from pathlib import Path

import grpc
import pytest

from trajopt_client import Client, TrajoptError, bundle_meshes

from support import SOURCE_DIR

# A closed tetrahedron, 10 cm on a side.
TETRAHEDRON_STL = (SOURCE_DIR / "tests" / "data" / "mesh_bot" / "tetra.stl").read_text()


def urdf(mesh_uri: str) -> str:
    """A one-joint robot whose base collides as the mesh `mesh_uri`."""
    return f"""<?xml version="1.0"?>
<robot name="mesh_bot">
  <link name="base">
    <visual><geometry><mesh filename="{mesh_uri}"/></geometry></visual>
    <collision><geometry><mesh filename="{mesh_uri}"/></geometry></collision>
  </link>
  <joint name="swivel" type="revolute">
    <parent link="base"/><child link="tip"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <link name="tip">
    <collision><geometry><box size="0.05 0.05 0.05"/></geometry></collision>
  </link>
</robot>
"""


def make_package(folder: Path, name: str) -> Path:
    """A ROS package at `folder` named `name` (not the folder's name, so only
    package.xml can tell) holding meshes/base.stl."""
    (folder / "meshes").mkdir(parents=True)
    (folder / "package.xml").write_text(
        f'<?xml version="1.0"?>\n<package format="3">\n  <name>{name}</name>\n'
        "  <version>0.1.0</version>\n</package>\n")
    (folder / "meshes" / "base.stl").write_text(TETRAHEDRON_STL)
    return folder


def test_bundles_a_package_uri_of_the_urdfs_own_package(client: Client, tmp_path: Path) -> None:
    package = make_package(tmp_path / "src" / "bot_description_folder", "mesh_bot_description")
    uri = "package://mesh_bot_description/meshes/base.stl"
    (package / "urdf").mkdir()
    (package / "urdf" / "bot.urdf").write_text(urdf(uri))

    robot = client.register_robot(package / "urdf" / "bot.urdf")
    assert robot.name == "mesh_bot"
    assert robot.mesh_count == 1
    assert robot.joint_names == ["swivel"]
    # Only collision meshes travel (the visual one names the same file here).
    assert bundle_meshes(package / "urdf" / "bot.urdf") == {uri: TETRAHEDRON_STL.encode()}


def test_finds_a_sibling_package_of_the_urdfs_package(tmp_path: Path) -> None:
    make_package(tmp_path / "ws" / "src" / "meshes_pkg", "bot_meshes")
    robot_dir = tmp_path / "ws" / "src" / "bot_description" / "urdf"
    robot_dir.mkdir(parents=True)
    (robot_dir / "bot.urdf").write_text(urdf("package://bot_meshes/meshes/base.stl"))
    assert list(bundle_meshes(robot_dir / "bot.urdf")) == ["package://bot_meshes/meshes/base.stl"]


def test_finds_a_package_under_package_paths(tmp_path: Path) -> None:
    make_package(tmp_path / "opt" / "share" / "deep" / "bot_meshes", "bot_meshes")
    # Crawled first, were it not for COLCON_IGNORE.
    ignored = make_package(tmp_path / "opt" / "share" / "a_ignored" / "bot_meshes", "bot_meshes")
    (ignored / "meshes" / "base.stl").write_text("solid ignored\nendsolid ignored\n")
    (ignored.parent / "COLCON_IGNORE").touch()
    (tmp_path / "robot").mkdir()
    (tmp_path / "robot" / "bot.urdf").write_text(urdf("package://bot_meshes/meshes/base.stl"))

    with pytest.raises(TrajoptError) as caught:
        bundle_meshes(tmp_path / "robot" / "bot.urdf")
    assert (caught.value.code, caught.value.reason, caught.value.field) == (
        grpc.StatusCode.NOT_FOUND, "MESH_NOT_FOUND", "meshes")

    meshes = bundle_meshes(tmp_path / "robot" / "bot.urdf", package_paths=[tmp_path / "opt"])
    assert meshes == {"package://bot_meshes/meshes/base.stl": TETRAHEDRON_STL.encode()}


def test_falls_back_to_the_cpp_clients_rules_inside_the_urdfs_folder(tmp_path: Path) -> None:
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "base.stl").write_text(TETRAHEDRON_STL)
    # No package is named "not_a_package": root/<name>/rest, then root/rest.
    for uri in ("package://not_a_package/meshes/base.stl", "package://meshes/base.stl",
                "meshes/base.stl", f"file://{tmp_path}/meshes/base.stl"):
        (tmp_path / "bot.urdf").write_text(urdf(uri))
        assert bundle_meshes(tmp_path / "bot.urdf") == {uri: TETRAHEDRON_STL.encode()}, uri


def test_a_fallback_path_outside_the_model_root_is_rejected(tmp_path: Path) -> None:
    (tmp_path / "outside.stl").write_text(TETRAHEDRON_STL)
    (tmp_path / "robot").mkdir()
    (tmp_path / "robot" / "bot.urdf").write_text(urdf("../outside.stl"))
    with pytest.raises(TrajoptError) as caught:
        bundle_meshes(tmp_path / "robot" / "bot.urdf")
    assert (caught.value.code, caught.value.reason) == (
        grpc.StatusCode.INVALID_ARGUMENT, "MESH_OUTSIDE_ROOT")
    # A wider model root lets it in, as in the C++ client.
    assert list(bundle_meshes(tmp_path / "robot" / "bot.urdf", model_root=tmp_path)) == [
        "../outside.stl"]


def test_a_missing_mesh_names_every_path_tried(client: Client, tmp_path: Path) -> None:
    (tmp_path / "bot.urdf").write_text(urdf("package://nowhere/meshes/base.stl"))
    with pytest.raises(TrajoptError) as caught:
        client.register_robot(tmp_path / "bot.urdf")
    assert caught.value.reason == "MESH_NOT_FOUND"
    assert str(tmp_path / "nowhere" / "meshes" / "base.stl") in caught.value.message
    assert str(tmp_path / "meshes" / "base.stl") in caught.value.message


def test_a_urdf_that_does_not_parse_is_urdf_parse_error(tmp_path: Path) -> None:
    (tmp_path / "bad.urdf").write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(TrajoptError) as caught:
        bundle_meshes(tmp_path / "bad.urdf")
    assert (caught.value.reason, caught.value.field) == ("URDF_PARSE_ERROR", "urdf")
    with pytest.raises(TrajoptError) as caught:
        bundle_meshes(tmp_path / "missing.urdf")
    assert (caught.value.code, caught.value.reason) == (grpc.StatusCode.NOT_FOUND,
                                                        "FILE_NOT_FOUND")
