# The deployment files (deploy/, Dockerfile) checked against the real server,
# and scale-out over several real trajopt-server processes behind nginx
# (/usr/sbin/nginx, Debian nginx-light) and the client's round_robin.
trajopt_test(deploy_files_test SOURCES deploy_files_test.cc
             DEPS trajopt_server_test_support yaml-cpp nlohmann_json::nlohmann_json fmt::fmt)
trajopt_test(replicas_test SOURCES replicas_test.cc
             DEPS trajopt_server_test_support trajopt_io nlohmann_json::nlohmann_json fmt::fmt)
# The tests start (and ldd) the binaries; build them with the tests.
add_dependencies(deploy_files_test trajopt-server trajopt)
add_dependencies(replicas_test trajopt-server)
# Every error reason in engine/ and server/ is named in server/README.md.
add_test(NAME reasons_test
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/reasons_test.py ${PROJECT_SOURCE_DIR})
