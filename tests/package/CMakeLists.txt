# A consumer of the installed package: find_package(cdpm CONFIG REQUIRED), link cdpm::cdpm.
cmake_minimum_required(VERSION 3.25)
project(cdpm_consumer LANGUAGES CXX)
find_package(cdpm CONFIG REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE cdpm::cdpm)
