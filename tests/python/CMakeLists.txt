# The Python package (client/python) as a user gets it: Debian's python3 runs
# pytest, whose conftest.py installs the package into a fresh venv offline
# (python3 -m venv --system-site-packages; pip install --no-build-isolation
# --no-index) and starts a real trajopt-server from bin/ on loopback.
add_test(NAME python_package_test
         COMMAND /usr/bin/python3 -m pytest -p no:cacheprovider -q ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python_package_test PROPERTIES
                     ENVIRONMENT "TRAJOPT_BIN_DIR=${CMAKE_BINARY_DIR}/bin" TIMEOUT 300)
