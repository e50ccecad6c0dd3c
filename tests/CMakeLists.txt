find_package(Catch2 2 REQUIRED)
include(Catch)

# One Catch2 file per module, named after it.
set(TETSTREAM_TEST_SOURCES
  core_vertex.cpp
  core_edge_order.cpp
  core_kuhn_box.cpp
  core_triangle_templates.cpp
  core_tet_templates.cpp
  core_configurations.cpp
  core_refine.cpp
  core_conformity.cpp
  core_quality.cpp)
add_executable(tetstream_tests ${TETSTREAM_TEST_SOURCES})
target_link_libraries(tetstream_tests PRIVATE tetstream::core tetstream::criteria Catch2::Catch2WithMain tetstream_warnings)
target_include_directories(tetstream_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(tetstream_tests PRIVATE TETSTREAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(tetstream_tests)

# The command-line program: its checks must pass and its errors be clear.
add_test(NAME cli.version COMMAND tetstream --version)
set_tests_properties(cli.version PROPERTIES PASS_REGULAR_EXPRESSION "tetstream ${PROJECT_VERSION}")
add_test(NAME cli.selftest COMMAND tetstream selftest)
set_tests_properties(cli.selftest PROPERTIES PASS_REGULAR_EXPRESSION "selftest: OK")
add_test(NAME cli.demo_small COMMAND tetstream demo --cells 8 --min-length 0.02)
set_tests_properties(cli.demo_small PROPERTIES PASS_REGULAR_EXPRESSION "demo: OK")
add_test(NAME cli.bad_option COMMAND tetstream demo --jitter 0.5)
set_tests_properties(cli.bad_option PROPERTIES WILL_FAIL TRUE)
