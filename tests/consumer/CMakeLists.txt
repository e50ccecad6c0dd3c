# A project of a user's own, built against the installed tetstream package:
# it streams its own criterion through the library (tests/CMakeLists.txt
# installs tetstream, configures this, builds and runs it).
cmake_minimum_required(VERSION 3.25)
project(tetstream_consumer LANGUAGES CXX)
find_package(tetstream 0.1 CONFIG REQUIRED)
add_executable(stream_own_criterion stream_own_criterion.cpp)
target_link_libraries(stream_own_criterion PRIVATE tetstream::stream)
