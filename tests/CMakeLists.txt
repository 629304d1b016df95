find_package(Catch2 2.13 REQUIRED)
include(Catch)

add_library(cdpm_catch_main STATIC catch_main.cpp)
target_link_libraries(cdpm_catch_main PUBLIC Catch2::Catch2)
# C++20 as the library (GCC's default gnu++17 hid this; clang's default C++14 has no std::filesystem).
target_compile_features(cdpm_catch_main PRIVATE cxx_std_20)

# One test program per module folder: tests/<module>/*_test.cpp (tagged [<module>]).
foreach(module core geometry model cables statics workspace dynamics compare io apps)
  file(GLOB module_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp)
  if(NOT module_sources)
    continue()
  endif()
  add_executable(test_${module} ${module_sources})
  target_include_directories(test_${module} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(test_${module} PRIVATE cdpm::cdpm cdpm_catch_main cdpm_warnings)
  target_compile_definitions(test_${module} PRIVATE
    CDPM_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    CDPM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  # Exit status 77: the test could not run here and says why (CDPM_SKIP): ctest shows "Skipped".
  # --warn NoTests: a test name that matches nothing fails instead of passing vacuously (a ';'
  # in a name splits it into two ctest entries that match no test).
  catch_discover_tests(test_${module} TEST_PREFIX "${module}: " EXTRA_ARGS --warn NoTests
                       PROPERTIES LABELS "${module}" SKIP_RETURN_CODE 77)
  # A program that cannot list its tests (a crash at start-up, e.g. under a sanitizer) would make
  # test discovery register none of them, silently: this entry fails instead.
  add_test(NAME "${module}: the test program lists its test cases" COMMAND test_${module} --list-test-names-only)
  set_tests_properties("${module}: the test program lists its test cases" PROPERTIES LABELS "${module}"
                       PASS_REGULAR_EXPRESSION "[a-z]" FAIL_REGULAR_EXPRESSION "ERROR|CHECK failed|Sanitizer")
endforeach()

if(TARGET test_apps)
  add_dependencies(test_apps cdpm_static cdpm_dyn cdpm_compare cdpm_workspace)
  target_compile_definitions(test_apps PRIVATE CDPM_STATIC_EXE="$<TARGET_FILE:cdpm_static>"
                             CDPM_DYN_EXE="$<TARGET_FILE:cdpm_dyn>")
endif()

# The installed package works for a consumer: install to a scratch prefix, then configure and
# build tests/package against it with find_package(cdpm CONFIG REQUIRED), then run it.
add_test(NAME "package: install and consume"
  COMMAND ${CMAKE_COMMAND}
    -DCDPM_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/package
    -DWORK_DIR=${PROJECT_BINARY_DIR}/package_test
    -DDATA_DIR=${PROJECT_SOURCE_DIR}/data
    -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run_package_test.cmake)
set_tests_properties("package: install and consume" PROPERTIES LABELS "package")

# Issue 12's test matrix (data/reference/moordyn/matrix: records made by MoorDyn and by the lumped
# scheme, each with a known hidden effect): one test per record, cdpm_compare run on the committed
# CSV and judged by scripts/moordyn/matrix.py --check (numpy). Opt-in with the heavy tests
# (-DCDPM_HEAVY_TESTS=ON, then ctest -L matrix: ~10 min on 2 cores).
if(CDPM_HEAVY_TESTS AND TARGET cdpm_compare)
  find_package(Python3 COMPONENTS Interpreter)
  set(cdpm_matrix_script "${PROJECT_SOURCE_DIR}/scripts/moordyn/matrix.py")
  if(Python3_Interpreter_FOUND)
    execute_process(COMMAND ${Python3_EXECUTABLE} ${cdpm_matrix_script} --list OUTPUT_VARIABLE cdpm_matrix_records
                    RESULT_VARIABLE cdpm_matrix_rc ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
  endif()
  if(Python3_Interpreter_FOUND AND cdpm_matrix_rc EQUAL 0)
    string(REPLACE "\n" ";" cdpm_matrix_records "${cdpm_matrix_records}")
    foreach(record IN LISTS cdpm_matrix_records)
      add_test(NAME "matrix: ${record}"
               COMMAND ${Python3_EXECUTABLE} ${cdpm_matrix_script} --build ${PROJECT_BINARY_DIR}
                       --cache ${PROJECT_BINARY_DIR}/matrix --check ${record})
      set_tests_properties("matrix: ${record}" PROPERTIES LABELS "heavy;matrix")
    endforeach()
  else()
    message(WARNING "CDPM_HEAVY_TESTS: no Python 3 with numpy, the matrix tests (label matrix) are not registered")
  endif()
endif()

# docs/formats.md keeps every key and column of the public format contract. The contract is
# checked from a snapshot in the repository (tests/docs/formats_spec.md), so the test runs the same
# in any checkout and a change of the contract is a reviewed commit; when the shared spec is beside
# the checkout (../shared/spec/formats.md, as in CI), a second test says whether the snapshot is
# still a verbatim copy of it. CDPM_FORMATS_SPEC points the check at another copy of the contract.
set(CDPM_FORMATS_SPEC "${CMAKE_CURRENT_SOURCE_DIR}/docs/formats_spec.md" CACHE FILEPATH
    "The format contract that docs/formats.md must keep (a snapshot of ../shared/spec/formats.md)")
add_executable(test_docs docs/formats_test.cpp)
target_link_libraries(test_docs PRIVATE cdpm_catch_main cdpm_warnings)
target_compile_features(test_docs PRIVATE cxx_std_20)
target_compile_definitions(test_docs PRIVATE CDPM_FORMATS_SPEC="${CDPM_FORMATS_SPEC}"
                           CDPM_FORMATS_DOC="${PROJECT_SOURCE_DIR}/docs/formats.md")
catch_discover_tests(test_docs TEST_PREFIX "docs: " PROPERTIES LABELS "docs")
get_filename_component(cdpm_shared_spec "${PROJECT_SOURCE_DIR}/../shared/spec/formats.md" ABSOLUTE)
if(EXISTS "${cdpm_shared_spec}")
  add_test(NAME "docs: the contract snapshot is the shared spec verbatim"
           COMMAND ${CMAKE_COMMAND} -E compare_files "${cdpm_shared_spec}" "${CDPM_FORMATS_SPEC}")
  set_tests_properties("docs: the contract snapshot is the shared spec verbatim" PROPERTIES LABELS "docs")
else()
  message(STATUS "${cdpm_shared_spec} not found: the formats.md check uses the snapshot alone")
endif()
