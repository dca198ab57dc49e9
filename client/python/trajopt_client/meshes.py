"""The mesh files a URDF names, read from disk for RegisterRobotRequest.meshes.

Like the C++ client (client/client.cc, RobotRequestFromFiles), the bundle
holds the collision meshes only, keyed by the URI exactly as the URDF spells
it: the server loads no visual geometry, and the robot id, a hash of what is
sent, then comes out the same from either client.

A URI resolves to the first of these that exists:

- ``package://NAME/rest``: as ROS resolves it, ``rest`` inside the package
  whose package.xml has ``<name>NAME</name>``. The package is looked for in
  the URDF's folder and each of its parents (the folder itself, then its
  direct subfolders: the URDF's own package and its siblings in a
  workspace), then under each of ``package_paths``, crawled as ROS crawls
  ROS_PACKAGE_PATH (packages do not nest; hidden folders and those holding
  CATKIN_IGNORE, COLCON_IGNORE or AMENT_IGNORE are passed over).
- Failing that, the C++ client's rules inside the model root (``model_root``,
  default the URDF's folder): ``package://NAME/rest`` is root/NAME/rest, else
  root/rest; ``package://rest`` is root/rest; ``file:///abs`` and ``/abs`` the
  absolute path; ``file://rel`` and ``rel`` relative to the URDF's folder. A
  path there that leaves the root (``..``, a symlink) is MESH_OUTSIDE_ROOT.

A mesh found nowhere is MESH_NOT_FOUND, naming every path tried.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

import grpc

from trajopt_client._files import PathLike, decode_text, read_file
from trajopt_client.errors import TrajoptError

_PACKAGE = "package://"
_FILE = "file://"
_IGNORE_MARKERS = ("CATKIN_IGNORE", "COLCON_IGNORE", "AMENT_IGNORE")


def collision_mesh_uris(urdf_xml: str, source: str) -> list[str]:
    """The mesh URIs of every <link>'s <collision> geometry, in file order and
    each once. `source` names the URDF in errors (URDF_PARSE_ERROR)."""
    try:
        robot = ET.fromstring(urdf_xml)
    except ET.ParseError as error:
        raise TrajoptError(grpc.StatusCode.INVALID_ARGUMENT, "URDF_PARSE_ERROR",
                           f"{source}: {error}", "urdf") from None
    if robot.tag != "robot":
        raise TrajoptError(grpc.StatusCode.INVALID_ARGUMENT, "URDF_PARSE_ERROR",
                           f"{source}: no <robot> element", "urdf")
    uris: list[str] = []
    for link in robot.findall("link"):
        for collision in link.findall("collision"):
            geometry = collision.find("geometry")
            mesh = geometry.find("mesh") if geometry is not None else None
            uri = mesh.get("filename") if mesh is not None else None
            if uri is not None and uri not in uris:
                uris.append(uri)
    return uris


def _package_name(folder: Path) -> str | None:
    """The <name> of folder/package.xml; None when there is none or it does
    not parse."""
    manifest = folder / "package.xml"
    try:
        if not manifest.is_file():
            return None
        name = ET.parse(manifest).getroot().findtext("name")
    except (OSError, ET.ParseError):
        return None
    return name.strip() if name else None


def _subfolders(folder: Path) -> list[Path]:
    try:
        return sorted(p for p in folder.iterdir() if p.is_dir())
    except OSError:
        return []


class MeshResolver:
    """Reads the meshes one URDF names (the rules in the module docstring)."""

    def __init__(self, urdf_path: PathLike, package_paths: Iterable[PathLike] = (),
                 model_root: PathLike | None = None) -> None:
        self._urdf_dir = Path(os.path.realpath(Path(urdf_path).absolute().parent))
        self._root = Path(os.path.realpath(model_root)) if model_root else self._urdf_dir
        if model_root and not self._root.is_dir():
            raise TrajoptError(grpc.StatusCode.NOT_FOUND, "FILE_NOT_FOUND",
                               f"model root '{model_root}' of '{urdf_path}': not a folder")
        if not _is_inside(self._urdf_dir, self._root):
            raise TrajoptError(grpc.StatusCode.INVALID_ARGUMENT, "URDF_OUTSIDE_ROOT",
                               f"URDF '{urdf_path}' is outside its model root '{self._root}'")
        self._package_paths = [Path(p) for p in package_paths]
        self._packages: dict[str, Path | None] = {}

    def find_package(self, name: str) -> Path | None:
        """The folder of the ROS package `name`, or None."""
        if name not in self._packages:
            self._packages[name] = self._search(name)
        return self._packages[name]

    def _search(self, name: str) -> Path | None:
        for folder in (self._urdf_dir, *self._urdf_dir.parents):
            for candidate in (folder, *_subfolders(folder)):
                if _package_name(candidate) == name:
                    return candidate
        for top in self._package_paths:
            for here, folders, files in os.walk(top):
                if "package.xml" in files:
                    if _package_name(Path(here)) == name:
                        return Path(here)
                    folders.clear()  # packages do not nest
                    continue
                folders[:] = sorted(
                    f for f in folders if not f.startswith(".")
                    and not any(os.path.exists(os.path.join(here, f, m)) for m in _IGNORE_MARKERS))
        return None

    def read(self, uri: str) -> bytes:
        """The bytes of the mesh `uri` names; MESH_NOT_FOUND or
        MESH_OUTSIDE_ROOT (field "meshes") when it cannot be had."""
        # (path, whether it must stay inside the model root), first found wins.
        candidates: list[tuple[Path, bool]] = []
        if uri.startswith(_PACKAGE):
            rest = uri[len(_PACKAGE):]
            name, slash, inside = rest.partition("/")
            package = self.find_package(name) if slash and name else None
            if package is not None:
                candidates.append((package / inside, False))
            candidates.append((self._root / rest, True))
            if slash:
                candidates.append((self._root / inside, True))
        else:
            path = Path(uri[len(_FILE):] if uri.startswith(_FILE) else uri)
            candidates.append((path if path.is_absolute() else self._urdf_dir / path, True))
        tried: list[str] = []
        for candidate, confined in candidates:
            lexical = Path(os.path.normpath(candidate))
            if confined and not _is_inside(lexical, self._root):
                raise _outside(uri, f"resolves to '{lexical}'", self._root)
            if not candidate.exists():
                tried.append(str(lexical))
                continue
            real = Path(os.path.realpath(candidate))
            if confined and not _is_inside(real, self._root):
                raise _outside(uri, f"resolves (through a symlink) to '{real}'", self._root)
            try:
                return real.read_bytes()
            except OSError:  # a folder, or unreadable
                tried.append(str(lexical))
        raise TrajoptError(grpc.StatusCode.NOT_FOUND, "MESH_NOT_FOUND",
                           f"mesh '{uri}' not found (tried '{', '.join(tried)}')", "meshes")


def _is_inside(path: Path, root: Path) -> bool:
    return path == root or root in path.parents


def _outside(uri: str, where: str, root: Path) -> TrajoptError:
    return TrajoptError(grpc.StatusCode.INVALID_ARGUMENT, "MESH_OUTSIDE_ROOT",
                        f"mesh '{uri}' {where}, outside the model root '{root}'", "meshes")


def bundle_meshes(urdf_path: PathLike, package_paths: Iterable[PathLike] = (),
                  model_root: PathLike | None = None) -> dict[str, bytes]:
    """The collision meshes the URDF at `urdf_path` names, keyed by URI as the
    URDF spells it: what register_robot sends as RegisterRobotRequest.meshes.

    Args:
        urdf_path: the URDF file.
        package_paths: folders to look for ROS packages under, after the
            URDF's folder and its parents (e.g. the entries of
            ROS_PACKAGE_PATH).
        model_root: the folder the C++ client's fallback rules stay inside;
            None: the URDF's folder.

    Raises:
        TrajoptError: FILE_NOT_FOUND, URDF_PARSE_ERROR, URDF_OUTSIDE_ROOT,
            MESH_NOT_FOUND or MESH_OUTSIDE_ROOT.
    """
    urdf_xml = decode_text(read_file(urdf_path, "URDF"), str(urdf_path), "URDF_PARSE_ERROR", "urdf")
    resolver = MeshResolver(urdf_path, package_paths, model_root)
    return {uri: resolver.read(uri) for uri in collision_mesh_uris(urdf_xml, str(urdf_path))}

