"""The Python package (client/python) against a real trajopt-server.

Before any test is collected, client/python is installed into a fresh venv
the way its README tells a user to (python3 -m venv --system-site-packages,
then pip install --no-build-isolation --no-index: offline), and the venv's
site-packages is put first on sys.path, so the tests import the installed
package and never the source tree. One trajopt-server
($TRAJOPT_BIN_DIR/trajopt-server, set by tests/CMakeLists.txt) runs on
loopback for the whole session.

Run by ctest as: /usr/bin/python3 -m pytest tests/python (Debian's python3,
whose python3-grpcio and friends the venv sees).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import sysconfig
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import grpc
import pytest

from support import DEMO, SOURCE_DIR

if TYPE_CHECKING:  # importable only once pytest_configure installed it
    from trajopt_client import Client, Robot

_venv = Path(tempfile.mkdtemp(prefix="trajopt-py-venv-"))
_venv_python = _venv / "bin" / "python"


def pytest_configure(config: pytest.Config) -> None:
    steps = [
        [sys.executable, "-m", "venv", "--system-site-packages", str(_venv)],
        [str(_venv_python), "-m", "pip", "install", "--quiet", "--no-build-isolation",
         "--no-index", f"{SOURCE_DIR / 'client' / 'python'}[progress]"],
    ]
    for step in steps:
        done = subprocess.run(step, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if done.returncode != 0:
            pytest.exit(f"{' '.join(step)} failed ({done.returncode}):\n{done.stdout}", 1)
    site_packages = subprocess.run(
        [str(_venv_python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
        check=True, stdout=subprocess.PIPE, text=True).stdout.strip()
    assert site_packages != sysconfig.get_path("purelib")
    sys.path.insert(0, site_packages)


def pytest_unconfigure(config: pytest.Config) -> None:
    shutil.rmtree(_venv, ignore_errors=True)


@pytest.fixture(scope="session")
def venv_python() -> Path:
    """The interpreter of the venv the package is installed in."""
    return _venv_python


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def server(request: pytest.FixtureRequest) -> Iterator[str]:
    """The address of a trajopt-server on loopback; its log is printed when
    a test failed."""
    binary = Path(os.environ.get("TRAJOPT_BIN_DIR", SOURCE_DIR / "build" / "bin"),
                  "trajopt-server")
    if not binary.is_file():
        pytest.fail(f"{binary} not found: set TRAJOPT_BIN_DIR to the build's bin/ folder")
    address = f"127.0.0.1:{_free_port()}"
    log = tempfile.TemporaryFile()
    process = subprocess.Popen(
        [str(binary), f"--listen={address}", "--metrics-listen=off", "--workers=2"],
        stdout=log, stderr=subprocess.STDOUT)
    try:
        with grpc.insecure_channel(address) as channel:
            grpc.channel_ready_future(channel).result(timeout=30)
        yield address
    finally:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        if request.session.testsfailed:
            log.seek(0)
            sys.stderr.write("trajopt-server log:\n" + log.read().decode(errors="replace"))
        log.close()


@pytest.fixture(scope="session")
def client(server: str) -> Iterator[Client]:
    from trajopt_client import Client

    with Client(server, timeout_s=30) as c:
        yield c


@pytest.fixture(scope="session")
def demo_robot(client: Client) -> Robot:
    return client.register_robot(DEMO / "demo_arm.urdf", DEMO / "demo_arm.srdf")
