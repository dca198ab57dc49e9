# The browser viewer (server/viewer.h): Debian's python3 runs pytest, which
# starts trajopt-server from bin/ and headless Chromium (skipping the browser
# tests when `chromium` is not installed). The screenshots stay in viewer/.
add_test(NAME viewer_test
         COMMAND /usr/bin/python3 -m pytest -p no:cacheprovider -q ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(viewer_test PROPERTIES
  ENVIRONMENT "TRAJOPT_BIN_DIR=${CMAKE_BINARY_DIR}/bin;TRAJOPT_VIEWER_ARTEFACTS=${CMAKE_BINARY_DIR}/viewer"
  TIMEOUT 120)
