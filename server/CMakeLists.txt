# The planning service: gRPC services over the engine facade
# (engine/planning/planner.h), the worker pool, metrics and logs.
# The viewer's page and three.js (Debian's libjs-three), compiled in
# (server/viewer.h): the server serves them from memory, never from disk.
set(TRAJOPT_THREE_DIR /usr/share/javascript/three CACHE PATH "libjs-three's folder")
set(TRAJOPT_VIEWER_ASSETS
    index.html=${CMAKE_CURRENT_SOURCE_DIR}/viewer/index.html
    viewer.js=${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.js
    viewer.css=${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.css
    three.min.js=${TRAJOPT_THREE_DIR}/three.min.js
    OrbitControls.js=${TRAJOPT_THREE_DIR}/examples/js/controls/OrbitControls.js)
set(asset_files "")
foreach(asset IN LISTS TRAJOPT_VIEWER_ASSETS)
  string(REGEX REPLACE "^[^=]*=" "" file "${asset}")
  if(NOT EXISTS ${file})
    message(FATAL_ERROR "${file} is missing: install libjs-three (deploy/install-deps.sh)")
  endif()
  list(APPEND asset_files ${file})
endforeach()
string(REPLACE ";" "|" assets_arg "${TRAJOPT_VIEWER_ASSETS}")
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cc
          -DASSETS=${assets_arg} -P ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed_assets.cmake
  DEPENDS ${asset_files} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed_assets.cmake
  COMMENT "Embedding the viewer's page and three.js" VERBATIM)

trajopt_library(trajopt_server_lib
  SOURCES status_mapping.cc convert.cc mesh_sandbox.cc registry.cc cell_store.cc durable_store.cc
          worker_pool.cc metrics.cc logging.cc services.cc server.cc tls.cc tenants.cc viewer.cc
          memory_governor.cc malformed_request.cc call_support.cc needle_convert.cc
          needle_service.cc humanoid_convert.cc humanoid_service.cc
          ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cc
  DEPS trajopt_proto trajopt_etcd trajopt_planning trajopt_needle trajopt_kinematics trajopt_collision
       trajopt_io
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
