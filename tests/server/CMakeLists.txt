# The service over loopback: real trajopt-server processes (found through
# TRAJOPT_BIN_DIR), the C++ client, a Python client and the Prometheus tools;
# and, in process, the server's mesh sandbox and its error mapping.
add_library(trajopt_server_test_support STATIC server_process.cc)
target_link_libraries(trajopt_server_test_support PUBLIC trajopt_client trajopt_test_support
                      PkgConfig::HTTPLIB PRIVATE trajopt_io trajopt_warnings)

trajopt_test(service_test SOURCES service_test.cc
             DEPS trajopt_server_test_support nlohmann_json::nlohmann_json)
trajopt_test(mesh_sandbox_test SOURCES mesh_sandbox_test.cc DEPS trajopt_server_lib)
trajopt_test(status_mapping_test SOURCES status_mapping_test.cc DEPS trajopt_server_lib)
trajopt_test(hostile_input_test SOURCES hostile_input_test.cc DEPS trajopt_server_test_support fmt::fmt)
trajopt_test(concurrency_test SOURCES concurrency_test.cc DEPS trajopt_server_test_support fmt::fmt)
trajopt_test(metrics_test SOURCES metrics_test.cc
             DEPS trajopt_server_test_support nlohmann_json::nlohmann_json fmt::fmt)
trajopt_test(cell_service_test SOURCES cell_service_test.cc
             DEPS trajopt_server_test_support fmt::fmt nlohmann_json::nlohmann_json)
trajopt_test(needle_service_test SOURCES needle_service_test.cc
             DEPS trajopt_server_test_support fmt::fmt)
# The tests start the binaries; build them with the tests.
add_dependencies(service_test trajopt-server trajopt)
add_dependencies(metrics_test trajopt-server)
add_dependencies(hostile_input_test trajopt-server)
add_dependencies(concurrency_test trajopt-server)
add_dependencies(cell_service_test trajopt-server trajopt)
add_dependencies(needle_service_test trajopt-server trajopt)
# The Atlas walk it plans is the Fig. 8 demo's first footstep (bench/atlas_walks.h).
trajopt_test(humanoid_service_test SOURCES humanoid_service_test.cc
             DEPS trajopt_server_test_support trajopt_atlas_walks fmt::fmt
                  nlohmann_json::nlohmann_json)
add_dependencies(humanoid_service_test trajopt-server trajopt)

# Debian's python3 (python3-grpcio, python3-grpc-tools), not whatever python3
# comes first on PATH.
add_test(NAME python_client_test
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.py
                 ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}/proto ${PROJECT_SOURCE_DIR})

# The etcd client against a real etcd-server it starts itself (skips when
# /usr/bin/etcd is missing).
# A real etcd on loopback for the etcd tests.
add_library(trajopt_etcd_test_support STATIC etcd_process.cc)
target_link_libraries(trajopt_etcd_test_support PUBLIC trajopt_etcd trajopt_test_support
                      PRIVATE trajopt_warnings)
trajopt_test(etcd_client_test SOURCES etcd_client_test.cc DEPS trajopt_etcd_test_support)
# Two trajopt-server replicas sharing cells through a real etcd (skips when
# /usr/bin/etcd is missing).
trajopt_test(cell_replicas_test SOURCES cell_replicas_test.cc
             DEPS trajopt_server_test_support trajopt_etcd_test_support fmt::fmt)
add_dependencies(cell_replicas_test trajopt-server)
# TLS, mutual TLS, bearer tokens, tenant scoping and quotas over loopback,
# with certificates the `openssl` command makes at test time; in process, the
# tokens file and the loopback check.
trajopt_test(security_test SOURCES security_test.cc
             DEPS trajopt_server_test_support trajopt_server_lib fmt::fmt)
add_dependencies(security_test trajopt-server trajopt)
# --data-dir: servers SIGKILLed during a burst of changes and restarted on
# their folder, damaged files, tenants and cells restored.
trajopt_test(durability_test SOURCES durability_test.cc
             DEPS trajopt_server_test_support fmt::fmt)
add_dependencies(durability_test trajopt-server)
# Work bounded before it runs: the memory governor, a gzip bomb, undecodable
# requests (tests/server/hardening_test.cc).
trajopt_test(hardening_test SOURCES hardening_test.cc
             DEPS trajopt_server_test_support fmt::fmt)
add_dependencies(hardening_test trajopt-server)
