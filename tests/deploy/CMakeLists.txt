# The deployment files (deploy/, Dockerfile) checked against the real server.
trajopt_test(deploy_files_test SOURCES deploy_files_test.cc
             DEPS trajopt_server_test_support yaml-cpp nlohmann_json::nlohmann_json fmt::fmt)
# The test starts (and ldd) the binaries; build them with it.
add_dependencies(deploy_files_test trajopt-server trajopt)
