# The library: one target, sources grouped by module along the data flow.
# Sources are globbed per module (geometry, model, cables, statics, io, ...): adding a file to
# a module folder adds it to the library.
file(GLOB_RECURSE CDPM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cdpm ${CDPM_SOURCES})
add_library(cdpm::cdpm ALIAS cdpm)
target_compile_features(cdpm PUBLIC cxx_std_20)
set_target_properties(cdpm PROPERTIES CXX_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)
target_include_directories(cdpm PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(cdpm
  PUBLIC Eigen3::Eigen
  PRIVATE SUNDIALS::kinsol_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixdense_shared
          SUNDIALS::sunlinsoldense_shared SUNDIALS::sunmatrixband_shared SUNDIALS::sunlinsolband_shared
          SUNDIALS::arkode_shared SUNDIALS::cvode_shared SUNDIALS::sunmatrixsparse_shared
          SUNDIALS::sunlinsolklu_shared
          yaml-cpp
          $<BUILD_INTERFACE:cdpm_warnings>)
