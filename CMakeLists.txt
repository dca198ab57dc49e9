cmake_minimum_required(VERSION 3.25)
project(trajopt_service VERSION 0.1.0 LANGUAGES CXX)

# The main job is a Release build; tests use Debug (see deploy/test.sh).
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# Eigen at -O0 is 20-50x slower, which makes planning tests crawl; -O1 keeps
# debug builds debuggable and asserts on (executables' own sources are the
# exception: see trajopt_executable). Their debug information is line
# tables only (-g1): sanitizer reports and backtraces need no more, and it
# halves the compile time of the template-heavy files under ASan
# (interior_point_solver.cc 42 -> 22 s, trajopt_bench.cc 101 -> 65 s).
# Configure with -DTRAJOPT_DEBUG_INFO=-g to see locals in a debugger.
set(TRAJOPT_DEBUG_INFO "-g1" CACHE STRING "Debug information of Debug builds (-g1: line tables)")
set(CMAKE_CXX_FLAGS_DEBUG "-O1 ${TRAJOPT_DEBUG_INFO}")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

set(TRAJOPT_SANITIZE "" CACHE STRING "Comma-separated sanitizers, e.g. address,undefined")
# UBSan's vptr, alignment and null checks instrument every member call and
# every pointer dereference, which makes them most of the sanitizers' compile
# time (GCC 12, engine/kinematics/robot_model.cc: none 9 s, address 15 s,
# address,undefined 35 s, and 15 s without these three). ASan already reports
# a null dereference (SEGV on address 0), x86-64 and arm64 load unaligned
# scalars, and the code's few downcasts follow a type tag (urdf::Geometry's
# type). So they are off unless this is emptied.
set(TRAJOPT_NO_SANITIZE "vptr,alignment,null" CACHE STRING
    "UBSan checks left out of sanitizer and fuzzing builds")
set(ubsan_omitted "")
if(TRAJOPT_NO_SANITIZE)
  set(ubsan_omitted -fno-sanitize=${TRAJOPT_NO_SANITIZE})
endif()
if(TRAJOPT_SANITIZE)
  add_compile_options(-fsanitize=${TRAJOPT_SANITIZE} -fno-omit-frame-pointer)
  if(TRAJOPT_SANITIZE MATCHES "undefined")
    add_compile_options(${ubsan_omitted})
  endif()
  add_link_options(-fsanitize=${TRAJOPT_SANITIZE})
endif()

# Options for code protoc generates (proto/): under ASan and UBSan it is not
# instrumented, as libprotobuf and libgrpc++ themselves are not; that took
# trajopt.pb.cc from 45 to 7 CPU-seconds. ThreadSanitizer and fuzzing builds
# keep instrumenting it: a race or a coverage edge may be in it.
set(TRAJOPT_GENERATED_CODE_OPTIONS "")
if(TRAJOPT_SANITIZE AND NOT TRAJOPT_SANITIZE MATCHES "thread")
  set(TRAJOPT_GENERATED_CODE_OPTIONS -fno-sanitize=all $<$<CONFIG:Debug>:-O0> $<$<CONFIG:Debug>:-g0>)
endif()

# mold links the 70-odd executables (every test binary carries the engine
# and the gRPC stack) about four times as fast as ld.bfd; without it the
# default linker is used.
find_program(TRAJOPT_MOLD mold)
if(TRAJOPT_MOLD)
  add_link_options(-fuse-ld=mold)
endif()

# The libFuzzer targets of tests/fuzz (deploy/fuzz.sh builds and runs them in
# build-fuzz/). Every library of that build carries libFuzzer's coverage
# instrumentation and ASan + UBSan; only the fuzzers link libFuzzer itself.
# UBSan's findings abort, so that libFuzzer keeps the input that caused them.
option(TRAJOPT_FUZZ "Build the libFuzzer targets (clang only)" OFF)
if(TRAJOPT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TRAJOPT_FUZZ needs clang: -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  if(TRAJOPT_SANITIZE)
    message(FATAL_ERROR "TRAJOPT_FUZZ sets its own sanitizers; leave TRAJOPT_SANITIZE empty")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined
                      ${ubsan_omitted}
                      -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

option(TRAJOPT_BUILD_TESTS "Build the test suite" ON)
option(TRAJOPT_BUILD_BENCH "Build the benchmarks" ON)

# --- Third-party packages, all from Debian 12 (deploy/install-deps.sh) -------
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(absl CONFIG REQUIRED)
# Double-precision Bullet: the float64 .pc adds -DBT_USE_DOUBLE_PRECISION,
# without which the float64 libraries silently break the ABI.
pkg_check_modules(BULLET64 REQUIRED IMPORTED_TARGET bullet-float64)
find_package(urdfdom CONFIG REQUIRED)
find_package(tinyxml2 CONFIG REQUIRED)
find_package(assimp CONFIG REQUIRED)
find_package(Qhull CONFIG REQUIRED)
pkg_check_modules(FCL REQUIRED IMPORTED_TARGET fcl)
pkg_check_modules(OMPL REQUIRED IMPORTED_TARGET ompl)
find_package(yaml-cpp CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(fmt CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# The mesh parser's sandbox confines its child with a seccomp filter.
pkg_check_modules(SECCOMP REQUIRED IMPORTED_TARGET libseccomp)
find_package(Threads REQUIRED)

# Warnings apply to project code only; third-party headers come in as SYSTEM
# through imported targets. They are errors where the compiler is the one CI
# uses (deploy/test.sh turns TRAJOPT_WERROR on), not in users' builds, where a
# newer compiler's new warning must not break the build. GCC 12's -Wrestrict
# reports false overlaps in inlined std::string copies at -O2 (GCC bug 105329),
# so in a Release build it stays a warning even under TRAJOPT_WERROR.
option(TRAJOPT_WERROR "Treat compiler warnings as errors" OFF)
add_library(trajopt_warnings INTERFACE)
target_compile_options(trajopt_warnings INTERFACE -Wall -Wextra)
if(TRAJOPT_WERROR)
  target_compile_options(trajopt_warnings INTERFACE -Werror
                         $<$<CXX_COMPILER_ID:GNU>:-Wno-error=restrict>)
endif()
if(TRAJOPT_SANITIZE)
  # GCC 12 with -fsanitize=address reports false 'maybe-uninitialized' errors
  # inside libstdc++ (std::regex's std::function members); real uses of
  # uninitialized memory are what the sanitizers themselves catch.
  target_compile_options(trajopt_warnings INTERFACE -Wno-maybe-uninitialized)
endif()

# What every executable (main, test, benchmark) links instead of
# trajopt_warnings. Its own sources only drive work that the libraries do, so
# Debug builds compile them at -O0: under ASan + UBSan, -O1 took 2.2x as long
# on these template-heavy files (client/main.cc 59 -> 26 s, trajopt_bench.cc
# 82 -> 36 s, deploy_files_test.cc 68 -> 31 s; a CLI11 main alone 33 -> 11 s).
add_library(trajopt_executable INTERFACE)
target_link_libraries(trajopt_executable INTERFACE trajopt_warnings)
target_compile_options(trajopt_executable INTERFACE $<$<CONFIG:Debug>:-O0>)

# trajopt_library(NAME SOURCES ... DEPS ...): one static library per folder.
function(trajopt_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE trajopt_warnings)
endfunction()

add_subdirectory(engine)
add_subdirectory(proto)
add_subdirectory(server)
add_subdirectory(client)
if(TRAJOPT_BUILD_TESTS OR TRAJOPT_BUILD_BENCH)
  find_package(GTest CONFIG REQUIRED)
  add_subdirectory(tests/support)
endif()
if(TRAJOPT_BUILD_TESTS)
  include(GoogleTest)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TRAJOPT_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
  add_subdirectory(bench)
endif()
if(TRAJOPT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
