# C++ stubs of etcd's v3 gRPC API (KV, Watch, Lease), generated at build time
# from the .proto files that Debian's golang-etcd-server-dev installs, so the
# wire format is always the one of the packaged etcd-server. Their imports
# come from packages that golang-etcd-server-dev depends on: gogoproto
# (golang-github-gogo-protobuf-dev) and google/api/annotations.proto
# (golang-github-grpc-ecosystem-grpc-gateway-dev). They are compiled as
# installed: their options only steer the Go generator and etcd's JSON gateway
# and are inert in C++, so no stripped copies are needed.
set(gocode /usr/share/gocode/src)
find_path(TRAJOPT_ETCD_PROTO_ROOT etcd/etcdserver/etcdserverpb/rpc.proto
          PATHS ${gocode}/go.etcd.io NO_DEFAULT_PATH)
find_path(TRAJOPT_GOGOPROTO_ROOT gogoproto/gogo.proto
          PATHS ${gocode}/github.com/gogo/protobuf NO_DEFAULT_PATH)
find_path(TRAJOPT_GOOGLEAPIS_ROOT google/api/annotations.proto
          PATHS ${gocode}/github.com/grpc-ecosystem/grpc-gateway/third_party/googleapis
          NO_DEFAULT_PATH)
foreach(root TRAJOPT_ETCD_PROTO_ROOT TRAJOPT_GOGOPROTO_ROOT TRAJOPT_GOOGLEAPIS_ROOT)
  if(NOT ${root})
    message(FATAL_ERROR "etcd's .proto files were not found under ${gocode} (${root}): "
                        "install golang-etcd-server-dev (deploy/install-deps.sh)")
  endif()
endforeach()

# Each file relative to the root it is imported from.
set(etcd_protos etcd/etcdserver/etcdserverpb/rpc.proto etcd/mvcc/mvccpb/kv.proto
                etcd/auth/authpb/auth.proto)
set(gogo_protos gogoproto/gogo.proto)
set(googleapis_protos google/api/annotations.proto google/api/http.proto)

set(out ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${out})
list(TRANSFORM etcd_protos PREPEND ${TRAJOPT_ETCD_PROTO_ROOT}/ OUTPUT_VARIABLE inputs)
list(TRANSFORM gogo_protos PREPEND ${TRAJOPT_GOGOPROTO_ROOT}/ OUTPUT_VARIABLE gogo_inputs)
list(TRANSFORM googleapis_protos PREPEND ${TRAJOPT_GOOGLEAPIS_ROOT}/
     OUTPUT_VARIABLE googleapis_inputs)
list(APPEND inputs ${gogo_inputs} ${googleapis_inputs})
set(outputs ${out}/etcd/etcdserver/etcdserverpb/rpc.grpc.pb.cc
            ${out}/etcd/etcdserver/etcdserverpb/rpc.grpc.pb.h)
foreach(proto IN LISTS etcd_protos gogo_protos googleapis_protos)
  string(REGEX REPLACE "\\.proto$" "" stem ${proto})
  list(APPEND outputs ${out}/${stem}.pb.cc ${out}/${stem}.pb.h)
endforeach()

# etcd's own files are generated for code_size: reflection-based
# (de)serialisation instead of generated code. etcd traffic is a few small
# messages per cell operation, and it halves the compile time of rpc.pb.cc
# (ASan + UBSan, -O1: 26 -> 11 s). Not the imports: the google.api.http
# option is a message, and parsing it by reflection while protobuf builds
# rpc.proto's descriptor re-enters the descriptor pool's lock (a deadlock on
# the first call).
set(protoc_imports -I ${TRAJOPT_ETCD_PROTO_ROOT} -I ${TRAJOPT_GOGOPROTO_ROOT}
                   -I ${TRAJOPT_GOOGLEAPIS_ROOT})
add_custom_command(
  OUTPUT ${outputs}
  COMMAND protobuf::protoc ARGS --cpp_out=code_size:${out} ${protoc_imports} ${etcd_protos}
  COMMAND protobuf::protoc ARGS --cpp_out=${out} ${protoc_imports}
          ${gogo_protos} ${googleapis_protos}
  COMMAND protobuf::protoc ARGS --grpc_out=${out}
          --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
          ${protoc_imports} etcd/etcdserver/etcdserverpb/rpc.proto
  DEPENDS ${inputs} protobuf::protoc gRPC::grpc_cpp_plugin
  COMMENT "protoc etcd v3 API (${TRAJOPT_ETCD_PROTO_ROOT})"
  VERBATIM)

# Generated code is not held to the project's warning flags, nor
# instrumented under ASan and UBSan (TRAJOPT_GENERATED_CODE_OPTIONS).
add_library(trajopt_etcd_proto STATIC ${outputs})
target_include_directories(trajopt_etcd_proto SYSTEM PUBLIC ${out})
target_link_libraries(trajopt_etcd_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_compile_options(trajopt_etcd_proto PRIVATE ${TRAJOPT_GENERATED_CODE_OPTIONS})
