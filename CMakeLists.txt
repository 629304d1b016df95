cmake_minimum_required(VERSION 3.25)
project(cdpm VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Cable-driven parallel manipulators with long, heavy, elastic, variable-length cables")

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

string(COMPARE EQUAL "${CMAKE_SOURCE_DIR}" "${PROJECT_SOURCE_DIR}" CDPM_TOP_LEVEL)
option(CDPM_BUILD_TESTS "Build the Catch2 test suite" ${CDPM_TOP_LEVEL})
option(CDPM_BUILD_APPS "Build the command-line tools" ${CDPM_TOP_LEVEL})
option(CDPM_BUILD_BENCHMARKS "Build the Google Benchmark programs" ${CDPM_TOP_LEVEL})
option(CDPM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CDPM_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; scripts/fuzz.sh)" OFF)
if(CDPM_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CDPM_FUZZ=ON needs clang (libFuzzer is part of it): -DCMAKE_CXX_COMPILER=clang++, "
                      "with Debian's clang and libclang-rt-14-dev")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# SUNDIALS: the 6.x API (6.4 or later). SUNDIALS 7 removed the *SetErrHandlerFn calls the
# integrators use to capture solver messages and changed SUNContext_Create, so it is refused
# here, at configure time, rather than failing to compile. The search takes any version so
# that the refusal can say which one was found.
find_package(SUNDIALS CONFIG REQUIRED)
if(SUNDIALS_VERSION VERSION_LESS 6.4 OR NOT SUNDIALS_VERSION VERSION_LESS 7)
  message(FATAL_ERROR
    "cdpm needs SUNDIALS 6.x (>= 6.4, < 7): its integrators use the SUNDIALS 6 API "
    "(ARKStepSetErrHandlerFn, ERKStepSetErrHandlerFn, CVodeSetErrHandlerFn, SUNContext_Create(void*, ...)), "
    "which SUNDIALS 7.0 removed. Found SUNDIALS ${SUNDIALS_VERSION} in ${SUNDIALS_DIR}. "
    "Install a SUNDIALS 6.x >= 6.4 (Debian 12's libsundials-dev is 6.4.1) and, if it is not the "
    "one found, point -DSUNDIALS_DIR=<prefix>/lib/cmake/sundials at it.")
endif()
find_package(yaml-cpp REQUIRED)

# Strict warnings and sanitizers on our own targets only; nothing leaks to consumers.
add_library(cdpm_warnings INTERFACE)
target_compile_options(cdpm_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion)
# GCC 12 only: two middle-end warnings that fire inside the standard library and Eigen after
# inlining, on correct code; -isystem does not hide them (Eigen is already included that way: the
# warning is located in a system header but triggered by our code). A fresh Release build printed
# 14 of them (11 + 3; with their "inlined from ..." notes, 199 lines of output) and one real
# -Wconversion, which is fixed:
#  -Wrestrict     `"literal" + std::string&&` -> basic_string::_M_replace -> memcpy "may overlap
#                 up to 9223372036854775813 bytes" (GCC bug 105329; std::string only).
#  -Warray-bounds Eigen's SSE2 packet loads in a reduction over a dynamic-size Block of a
#                 fixed-size Vector6d (`load.head(3).norm()`): "array subscript 3 is outside array
#                 bounds of Vector6d[1]" on a path the runtime size never takes (GCC bug 106247,
#                 Eigen issue 2506).
# Other compilers and other GCC versions keep both; every other warning stays on everywhere, and
# the sanitizer build (CDPM_SANITIZE) still catches real out-of-bounds accesses.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 12
   AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(cdpm_warnings INTERFACE -Wno-restrict -Wno-array-bounds)
endif()
if(CDPM_SANITIZE)
  target_compile_options(cdpm_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                         -fno-sanitize-recover=undefined)
  target_link_options(cdpm_warnings INTERFACE -fsanitize=address,undefined)
  # Tests that replace operator new or read malloc statistics test for this (GCC defines
  # __SANITIZE_ADDRESS__, clang does not).
  target_compile_definitions(cdpm_warnings INTERFACE CDPM_SANITIZED=1)
endif()

add_subdirectory(src)
if(CDPM_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(CDPM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CDPM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(CDPM_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: benchmarks not built")
  endif()
endif()

# ---------------------------------------------------------------- install and export
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(DIRECTORY include/cdpm DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS cdpm EXPORT cdpmTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT cdpmTargets NAMESPACE cdpm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cdpm)
configure_package_config_file(cmake/cdpmConfig.cmake.in ${PROJECT_BINARY_DIR}/cdpmConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cdpm)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cdpmConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cdpmConfig.cmake ${PROJECT_BINARY_DIR}/cdpmConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cdpm)
