# The client library (proto stubs + file readers from engine/io and the
# kinematics layer's mesh URI resolution) and the `trajopt` CLI. The CLI's
# in-process `plan` runs the engine directly and prints results through the
# service's conversion (server/convert.h), so both paths print the same JSON.
trajopt_library(trajopt_client
  SOURCES client.cc
  DEPS trajopt_proto trajopt_io trajopt_kinematics gRPC::grpc++ tinyxml2::tinyxml2 fmt::fmt
       OpenSSL::Crypto)

# The authored Atlas walks (bench/atlas_walks.h, paper Sec. VII-A): `trajopt
# walk --fig8` plans the Fig. 8 demo, and the humanoid benchmark and tests
# plan them too, so the library is built whether or not the benchmarks are.
add_library(trajopt_atlas_walks STATIC ${PROJECT_SOURCE_DIR}/bench/atlas_walks.cc)
target_include_directories(trajopt_atlas_walks PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(trajopt_atlas_walks PUBLIC trajopt_planning PRIVATE trajopt_warnings)

# html_export.cc writes the viewer's page (server/viewer.h) for `plan --html`.
add_executable(trajopt main.cc html_export.cc needle_command.cc walk_command.cc)
target_link_libraries(trajopt PRIVATE trajopt_client trajopt_server_lib trajopt_atlas_walks
                      CLI11::CLI11 nlohmann_json::nlohmann_json trajopt_executable)
install(TARGETS trajopt RUNTIME DESTINATION bin)
