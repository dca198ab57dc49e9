"""The generated gRPC stubs, which setup.py writes into trajopt_client._proto
when the package is built (they are never in the source tree)."""

try:
    from trajopt_client._proto.google.rpc import error_details_pb2, status_pb2
    from trajopt_client._proto.trajopt.v1 import (humanoid_pb2, humanoid_pb2_grpc, needle_pb2,
                                                  needle_pb2_grpc, trajopt_pb2, trajopt_pb2_grpc)
except ImportError as error:
    raise ImportError(
        "trajopt_client: the generated gRPC stubs are missing; they are made when the package "
        "is built, so install it (python3 -m pip install --no-build-isolation ./client/python) "
        "instead of importing it from the source tree") from error

__all__ = ["error_details_pb2", "humanoid_pb2", "humanoid_pb2_grpc", "needle_pb2", "needle_pb2_grpc", "status_pb2", "trajopt_pb2",
           "trajopt_pb2_grpc"]
