# libFuzzer targets over the readers (CDPM_FUZZ=ON, clang only; scripts/fuzz.sh builds and runs
# them). The library's sources are compiled here again into static libraries: the readers (core,
# geometry, model, io) and the comparison's table readers (compare) instrumented for coverage
# under ASan and UBSan (a UBSan report aborts, so libFuzzer records it as a crash), and the rest
# (cables, statics, dynamics, workspace: only linked, never reached from a reader) plain at -O1,
# which keeps the build short.
set(src ${PROJECT_SOURCE_DIR}/src)
file(GLOB reader_sources CONFIGURE_DEPENDS ${src}/core/*.cpp ${src}/geometry/*.cpp ${src}/model/*.cpp
     ${src}/io/*.cpp)
file(GLOB compare_sources CONFIGURE_DEPENDS ${src}/compare/*.cpp)
file(GLOB_RECURSE all_sources CONFIGURE_DEPENDS ${src}/*.cpp)
set(rest_sources ${all_sources})
list(REMOVE_ITEM rest_sources ${reader_sources} ${compare_sources})
set(instrument -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

foreach(lib cdpm_fuzz_readers cdpm_fuzz_compare cdpm_fuzz_rest)
  if(lib STREQUAL cdpm_fuzz_readers)
    add_library(${lib} STATIC ${reader_sources})
    target_compile_options(${lib} PRIVATE ${instrument})
  elseif(lib STREQUAL cdpm_fuzz_compare)
    add_library(${lib} STATIC ${compare_sources})
    target_compile_options(${lib} PRIVATE ${instrument})
  else()
    add_library(${lib} STATIC ${rest_sources})
    target_compile_options(${lib} PRIVATE -O1 -g0)
  endif()
  target_compile_features(${lib} PUBLIC cxx_std_20)
  target_include_directories(${lib} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(${lib} PUBLIC Eigen3::Eigen yaml-cpp
    SUNDIALS::kinsol_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixdense_shared
    SUNDIALS::sunlinsoldense_shared SUNDIALS::sunmatrixband_shared SUNDIALS::sunlinsolband_shared
    SUNDIALS::arkode_shared SUNDIALS::cvode_shared SUNDIALS::sunmatrixsparse_shared SUNDIALS::sunlinsolklu_shared)
endforeach()

# Every target links all three as one group: the readers reference the rest too (the case
# reader checks simulation.integrator against the integrator list in dynamics/), and
# fuzz_measurements' table readers sit in the compare sources.
foreach(target fuzz_case fuzz_csv fuzz_measurements)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE -Wl,--start-group cdpm_fuzz_compare cdpm_fuzz_readers cdpm_fuzz_rest
                                          -Wl,--end-group)
  target_compile_definitions(${target} PRIVATE CDPM_FUZZ_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
