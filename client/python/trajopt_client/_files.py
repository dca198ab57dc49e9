"""Reading the user's files, with failures as TrajoptErrors."""

from __future__ import annotations

import os
from pathlib import Path

import grpc

from trajopt_client.errors import TrajoptError

PathLike = str | os.PathLike[str]


def read_file(path: PathLike, what: str) -> bytes:
    """The bytes of `path`; FILE_NOT_FOUND (NOT_FOUND) when it cannot be read."""
    try:
        return Path(path).read_bytes()
    except OSError as error:
        raise TrajoptError(grpc.StatusCode.NOT_FOUND, "FILE_NOT_FOUND",
                           f"{what} '{path}': {error.strerror or error}") from None


def decode_text(data: bytes, source: str, reason: str, field: str | None) -> str:
    """`data` as UTF-8 text (proto strings must be); INVALID_ARGUMENT
    `reason` when it is not."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise TrajoptError(grpc.StatusCode.INVALID_ARGUMENT, reason,
                           f"{source}: not UTF-8 ({error})", field) from None
