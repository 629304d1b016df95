add_executable(cdpm_static cdpm_static/main.cpp)
target_link_libraries(cdpm_static PRIVATE cdpm::cdpm cdpm_warnings)
install(TARGETS cdpm_static RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
