# Each folder is one layer and depends only on the folders listed before it.
# No folder here includes gRPC or protobuf headers.
add_subdirectory(common)
add_subdirectory(kinematics)
add_subdirectory(collision)
add_subdirectory(qp)
add_subdirectory(sco)
add_subdirectory(planning)
add_subdirectory(needle)
add_subdirectory(io)
