add_executable(cdpm_static cdpm_static/main.cpp)
target_link_libraries(cdpm_static PRIVATE cdpm::cdpm cdpm_warnings)
install(TARGETS cdpm_static RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
add_executable(cdpm_dyn cdpm_dyn/main.cpp)
target_link_libraries(cdpm_dyn PRIVATE cdpm::cdpm cdpm_warnings)
install(TARGETS cdpm_dyn RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# cdpm_workspace: workspace sweeps and design studies. MPI (Debian's libopenmpi-dev) is
# optional: found, cdpm_workspace splits the samples over `mpirun -np N` ranks.
add_executable(cdpm_workspace cdpm_workspace/main.cpp)
target_link_libraries(cdpm_workspace PRIVATE cdpm::cdpm cdpm_warnings)
option(CDPM_WITH_MPI "Build cdpm_workspace with MPI when CMake finds one" ON)
if(CDPM_WITH_MPI)
  find_package(MPI QUIET COMPONENTS CXX)
endif()
if(CDPM_WITH_MPI AND MPI_CXX_FOUND)
  target_sources(cdpm_workspace PRIVATE cdpm_workspace/mpi_communicator.cpp)
  target_link_libraries(cdpm_workspace PRIVATE MPI::MPI_CXX)
  target_compile_definitions(cdpm_workspace PRIVATE CDPM_WORKSPACE_MPI
                             CDPM_WORKSPACE_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  message(STATUS "cdpm_workspace: MPI ${MPI_CXX_VERSION} (${MPIEXEC_EXECUTABLE})")
else()
  message(STATUS "cdpm_workspace: built without MPI")
endif()
install(TARGETS cdpm_workspace RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The workspace tests run cdpm_workspace (and mpirun when MPI was found). test_workspace is
# defined by tests/, which the top level adds after apps/, so the hook-up is deferred to the
# end of the top-level directory. CDPM_HEAVY_TESTS registers the long reproductions as the
# ctest label `heavy` (opt-in: `cmake -DCDPM_HEAVY_TESTS=ON`, then `ctest -L heavy`).
option(CDPM_HEAVY_TESTS "Register the long workspace reproductions (ctest label heavy)" OFF)
function(cdpm_workspace_test_hooks)
  if(NOT TARGET test_workspace)
    return()
  endif()
  add_dependencies(test_workspace cdpm_workspace)
  target_compile_definitions(test_workspace PRIVATE CDPM_WORKSPACE_EXE="$<TARGET_FILE:cdpm_workspace>")
  if(CDPM_HEAVY_TESTS)
    add_test(NAME "workspace: heavy reproductions" COMMAND test_workspace "[heavy]")
    set_tests_properties("workspace: heavy reproductions" PROPERTIES LABELS "heavy")
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL cdpm_workspace_test_hooks)
add_executable(cdpm_compare cdpm_compare/main.cpp)
target_link_libraries(cdpm_compare PRIVATE cdpm::cdpm cdpm_warnings)
install(TARGETS cdpm_compare RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
