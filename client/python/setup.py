"""The build step of trajopt-client: the gRPC stubs are generated from the
checkout's proto/ (trajopt/v1/trajopt.proto, needle.proto, humanoid.proto and the
google/rpc protos the server's errors carry) by grpc_tools.protoc into the built package, as
trajopt_client._proto. They are never committed, so they always match the
proto of the checkout they are built from.

Metadata lives in pyproject.toml; this file only adds the step to build_py.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
# client/python/ sits two levels below the checkout's root.
PROTO_ROOT = HERE.parent.parent / "proto"
PROTOS = ("trajopt/v1/trajopt.proto", "trajopt/v1/needle.proto", "trajopt/v1/humanoid.proto",
          "google/rpc/status.proto", "google/rpc/error_details.proto")
SERVICE_PROTOS = ("trajopt/v1/trajopt.proto", "trajopt/v1/needle.proto",
                  "trajopt/v1/humanoid.proto")
STUB_PACKAGE = "trajopt_client._proto"


def generate_stubs(out_dir: Path) -> None:
    """Runs protoc on PROTOS into out_dir (emptied first) and makes every
    generated folder a package of STUB_PACKAGE."""
    from grpc_tools import protoc  # a build requirement, not a runtime one

    missing = [p for p in PROTOS if not (PROTO_ROOT / p).is_file()]
    if missing:
        sys.exit(f"trajopt-client: {', '.join(missing)} not found under {PROTO_ROOT}; "
                 "build from a trajopt-service checkout (client/python/ beside proto/)")
    shutil.rmtree(out_dir, ignore_errors=True)
    out_dir.mkdir(parents=True)
    # grpc_tools ships the well-known types (duration, wrappers, any).
    well_known = Path(protoc.__file__).resolve().parent / "_proto"
    common = ["grpc_tools.protoc", f"-I{PROTO_ROOT}", f"-I{well_known}", f"--python_out={out_dir}"]
    messages_only = [p for p in PROTOS if p not in SERVICE_PROTOS]
    for command in (common + messages_only,
                    common + [f"--grpc_python_out={out_dir}", *SERVICE_PROTOS]):
        if protoc.main(command) != 0:
            sys.exit(f"trajopt-client: protoc failed: {' '.join(command)}")
    # protoc writes absolute imports of the proto's own package
    # ("from trajopt.v1 import trajopt_pb2", in the services' modules and in
    # needle_pb2 and humanoid_pb2, which import trajopt.proto); inside trajopt_client they
    # must name the stub package instead.
    own = re.compile(r"^from (trajopt\.v1) import", re.MULTILINE)
    for root, _, files in os.walk(out_dir):
        Path(root, "__init__.py").touch()
        for name in files:
            if name.endswith(".py"):
                path = Path(root, name)
                path.write_text(own.sub(rf"from {STUB_PACKAGE}.\1 import", path.read_text()))


class BuildPyWithStubs(build_py):
    """build_py, then the stubs into the build tree."""

    def run(self) -> None:
        # pip builds in place: clear what an earlier build left in build/lib
        # (a module since removed would otherwise ship again).
        shutil.rmtree(Path(self.build_lib, "trajopt_client"), ignore_errors=True)
        super().run()
        generate_stubs(Path(self.build_lib, *STUB_PACKAGE.split(".")))


setup(cmdclass={"build_py": BuildPyWithStubs})
