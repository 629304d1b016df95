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
find_package(SUNDIALS 6.4 REQUIRED)
find_package(yaml-cpp REQUIRED)

# Strict warnings and sanitizers on our own targets only; nothing leaks to consumers.
add_library(cdpm_warnings INTERFACE)
target_compile_options(cdpm_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion)
if(CDPM_SANITIZE)
  target_compile_options(cdpm_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                         -fno-sanitize-recover=undefined)
  target_link_options(cdpm_warnings INTERFACE -fsanitize=address,undefined)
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
