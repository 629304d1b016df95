add_executable(bench_statics bench_statics.cpp)
target_link_libraries(bench_statics PRIVATE cdpm::cdpm benchmark::benchmark cdpm_warnings)
target_compile_definitions(bench_statics PRIVATE CDPM_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
