# stream: the command-line program (file format and pipeline come later).
find_package(CLI11 CONFIG REQUIRED)
add_executable(tetstream src/main.cpp src/demo.cpp src/selftest.cpp)
target_include_directories(tetstream PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tetstream PRIVATE tetstream::core tetstream::criteria CLI11::CLI11 tetstream_warnings)
target_compile_definitions(tetstream PRIVATE TETSTREAM_VERSION="${PROJECT_VERSION}")
