# The planning service: gRPC services over the engine facade
# (engine/planning/planner.h), the worker pool, metrics and logs.
trajopt_library(trajopt_server_lib
  SOURCES status_mapping.cc convert.cc mesh_sandbox.cc registry.cc cell_store.cc worker_pool.cc
          metrics.cc logging.cc services.cc server.cc tls.cc tenants.cc
  DEPS trajopt_proto trajopt_etcd trajopt_planning trajopt_kinematics trajopt_collision trajopt_io
       PkgConfig::SECCOMP
       gRPC::grpc++ gRPC::grpc++_reflection PkgConfig::HTTPLIB OpenSSL::Crypto
       spdlog::spdlog nlohmann_json::nlohmann_json fmt::fmt Threads::Threads)

add_executable(trajopt-server main.cc)
target_link_libraries(trajopt-server PRIVATE trajopt_server_lib CLI11::CLI11 trajopt_executable)

# The demo robot goes beside the binary (bin/../share/trajopt/models), in the
# build tree as in an install, so the default --model-dir finds it.
set(TRAJOPT_MODELS_SOURCE ${PROJECT_SOURCE_DIR}/models)
if(EXISTS ${TRAJOPT_MODELS_SOURCE})
  add_custom_command(TARGET trajopt-server POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${TRAJOPT_MODELS_SOURCE}
            ${CMAKE_BINARY_DIR}/share/trajopt/models
    COMMENT "Copying the demo models beside trajopt-server")
  install(DIRECTORY ${TRAJOPT_MODELS_SOURCE}/ DESTINATION share/trajopt/models)
endif()
install(TARGETS trajopt-server RUNTIME DESTINATION bin)

# The etcd v3 client through which replicas share cells (proto/etcd stubs).
trajopt_library(trajopt_etcd
  SOURCES etcd_client.cc
  DEPS trajopt_etcd_proto trajopt_common gRPC::grpc++ Threads::Threads)
