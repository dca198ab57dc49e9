"""The one exception type of trajopt_client.

The server attaches a google.rpc.Status to every error, in the trailing
metadata key grpc-status-details-bin, with a google.rpc.ErrorInfo: domain
"trajopt.dev", a stable UPPER_SNAKE_CASE reason, and metadata["field"] naming
the request field at fault when there is one. TrajoptError carries the gRPC
code, that reason and that field, so callers branch on `error.reason`, never
on the message text.

Errors found before anything is sent (a URDF that does not parse, a mesh
that is not found, a MoveIt YAML field that is wrong) are TrajoptErrors too,
with the reason the C++ client gives for the same fault.
"""

from __future__ import annotations

import grpc

from trajopt_client._stubs import error_details_pb2, status_pb2

_DETAILS_KEY = "grpc-status-details-bin"


class TrajoptError(Exception):
    """A failed call or rejected input.

    Attributes:
        code: the gRPC status code (grpc.StatusCode.INVALID_ARGUMENT, ...).
        reason: the ErrorInfo reason ("UNKNOWN_ROBOT", "MESH_NOT_FOUND", ...);
            None when the error carries none (a transport failure such as
            UNAVAILABLE or DEADLINE_EXCEEDED).
        field: the request field at fault ("goal.joint.state.positions"), or
            for local files the path inside the file
            ("world.collision_objects[3].pose"); None when the error names
            none.
        message: the human-readable text.
    """

    def __init__(self, code: grpc.StatusCode, reason: str | None, message: str,
                 field: str | None = None) -> None:
        self.code = code
        self.reason = reason
        self.field = field
        self.message = message
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f" ({self.field})" if self.field else ""
        return f"{self.code.name} {self.reason or ''}{where}: {self.message}"

    @classmethod
    def from_rpc_error(cls, error: grpc.RpcError) -> TrajoptError:
        """The TrajoptError for an error a stub raised (a grpc.Call)."""
        code: grpc.StatusCode = error.code()  # type: ignore[attr-defined]
        message: str = error.details() or ""  # type: ignore[attr-defined]
        metadata = error.trailing_metadata() or ()  # type: ignore[attr-defined]
        details = dict(metadata).get(_DETAILS_KEY)
        if details is None:
            return cls(code, None, message)
        status = status_pb2.Status.FromString(details)
        info = error_details_pb2.ErrorInfo()
        for detail in status.details:
            if detail.Unpack(info):
                return cls(code, info.reason or None, message, info.metadata.get("field"))
        return cls(code, None, message)
