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
  core_breadth_first.cpp
  core_conformity.cpp
  core_quality.cpp
  core_marching_tetrahedra.cpp
  core_inner_points.cpp
  core_edge_marks.cpp
  stream_tets_file.cpp
  stream_external_sort.cpp
  stream_refine_job.cpp
  stream_refine_stream.cpp
  stream_dataset.cpp
  stream_chunk_pipeline.cpp
  stream_verify_shares.cpp
  stream_mesh_chunker.cpp
  stream_import_export.cpp
  stream_import_bounded.cpp
  stream_tags.cpp
  stream_atomic_file.cpp
  stream_cli.cpp
  criteria_field.cpp
  criteria_band_exterior.cpp
  criteria_vdb_file_check.cpp
  criteria_grid_inner_points.cpp
  stream_surface_mesh.cpp
  stream_surface_refine.cpp
  stream_iso_surface.cpp
  stream_smooth_mesh.cpp
  docs_commands.cpp)
# The MPI driver's tests, where it is built (stream/CMakeLists.txt).
if(TARGET tetstream-mpi)
  list(APPEND TETSTREAM_TEST_SOURCES stream_mpi.cpp)
endif()
# Under the sanitizers, only the test files that instantiate the
# header-only parts themselves (the engine, the pipeline, the external
# sort, the criteria) are instrumented. The others drive the library and
# the command-line program, which are instrumented whole; instrumenting
# the drivers' own code cost four times compiling it plain. Apart,
# uninstrumented, in batches of their own (where OpenVDB's templates, the
# grid and .vdb file tests', are instantiated once), they took 183 s of
# CPU where they took 403 s, and the suite ran a minute sooner. (An
# in-process call of theirs may run a plain copy of a header template
# they share with the library; the program they mostly run is
# instrumented whole.)
# The drivers: the stream and docs tests but those of the header-only
# parts, then the grid and .vdb file tests (in one batch).
set(TETSTREAM_DRIVER_TESTS ${TETSTREAM_TEST_SOURCES})
list(FILTER TETSTREAM_DRIVER_TESTS INCLUDE REGEX "^(stream_|docs_)")
list(REMOVE_ITEM TETSTREAM_DRIVER_TESTS stream_external_sort.cpp stream_chunk_pipeline.cpp stream_refine_stream.cpp)
list(APPEND TETSTREAM_DRIVER_TESTS criteria_vdb_file_check.cpp criteria_field.cpp criteria_band_exterior.cpp)
# The settings every test file compiles with, instrumented or not.
function(tetstream_test_settings target)
  target_link_libraries(${target} PRIVATE tetstream::core tetstream::criteria tetstream::stream Catch2::Catch2WithMain
                                          tetstream_warnings)
  # stream/src: the tests of private parts (chunk_payload.h).
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/stream/src)
  target_compile_definitions(${target} PRIVATE TETSTREAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                               TETSTREAM_TEST_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/work"
                                               TETSTREAM_CLI="$<TARGET_FILE:tetstream>")
  if(TARGET tetstream-mpi)
    target_compile_definitions(${target} PRIVATE TETSTREAM_MPI_CLI="$<TARGET_FILE:tetstream-mpi>"
                                                 TETSTREAM_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  endif()
  # The programs the tests run are sanitized (whether or not the file is).
  if(TETSTREAM_SANITIZE OR TETSTREAM_SANITIZE_THREAD)
    target_compile_definitions(${target} PRIVATE TETSTREAM_SANITIZED)
  endif()
  # The test files in unity batches in every build (CMakeLists.txt says
  # why; a file with options of its own, below, is compiled alone).
  set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 6)
endfunction()
set(TETSTREAM_TEST_OBJECTS)
if(TETSTREAM_SANITIZE)
  list(REMOVE_ITEM TETSTREAM_TEST_SOURCES ${TETSTREAM_DRIVER_TESTS})
  add_library(tetstream_tests_uninstrumented OBJECT ${TETSTREAM_DRIVER_TESTS})
  target_compile_options(tetstream_tests_uninstrumented PRIVATE -fno-sanitize=all)
  tetstream_test_settings(tetstream_tests_uninstrumented)
  set(TETSTREAM_TEST_OBJECTS $<TARGET_OBJECTS:tetstream_tests_uninstrumented>)
  # The two test files that instantiate the engine and the pipeline with
  # many criteria took a quarter of the sanitizer build at -O1 (417 s of
  # CPU) and 118 s at -O0; they stay instrumented, unoptimised. (The
  # library's own instances stay at -O1: every command-line test runs them.)
  set_source_files_properties(stream_refine_stream.cpp core_refine.cpp PROPERTIES COMPILE_OPTIONS "-O0")
endif()
add_executable(tetstream_tests ${TETSTREAM_TEST_SOURCES} ${TETSTREAM_TEST_OBJECTS})
tetstream_test_settings(tetstream_tests)
add_dependencies(tetstream_tests tetstream)
if(TARGET tetstream-mpi)
  add_dependencies(tetstream_tests tetstream-mpi)
endif()
# Under the sanitizers: OpenVDB's own leak on a damaged file's error path
# (lsan.supp) is not ours to report.
# A test whose name ctest cuts (at a ';') runs no test case and would pass:
# "No tests ran" fails it.
set(TETSTREAM_TEST_PROPERTIES FAIL_REGULAR_EXPRESSION "No tests ran")
if(TETSTREAM_SANITIZE)
  list(APPEND TETSTREAM_TEST_PROPERTIES ENVIRONMENT
       "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp:print_suppressions=0")
endif()
catch_discover_tests(tetstream_tests PROPERTIES ${TETSTREAM_TEST_PROPERTIES})

# The command-line program: its checks must pass and its errors be clear.
add_test(NAME cli.version COMMAND tetstream --version)
set_tests_properties(cli.version PROPERTIES PASS_REGULAR_EXPRESSION "tetstream ${PROJECT_VERSION}")
add_test(NAME cli.selftest COMMAND tetstream selftest)
set_tests_properties(cli.selftest PROPERTIES PASS_REGULAR_EXPRESSION "selftest: OK")
add_test(NAME cli.demo_small COMMAND tetstream demo --cells 8 --min-length 0.02 --dir ${CMAKE_CURRENT_BINARY_DIR}/work/cli_demo)
set_tests_properties(cli.demo_small PROPERTIES PASS_REGULAR_EXPRESSION "demo: OK")
add_test(NAME cli.bad_option COMMAND tetstream demo --jitter 0.5)
set_tests_properties(cli.bad_option PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.refine_help COMMAND tetstream refine --help)
set_tests_properties(cli.refine_help PROPERTIES PASS_REGULAR_EXPRESSION "--min-length")
# The report of a grid refinement names its rules and grids, not the built-in sphere.
set(cli_report_dir ${CMAKE_CURRENT_BINARY_DIR}/work/cli_report)
add_test(NAME cli.refine_grid_report
         COMMAND sh -c "mkdir -p '${cli_report_dir}' && cd '${cli_report_dir}' && \
'$<TARGET_FILE:tetstream>' gen box --cells 4 -o box.tets && \
'$<TARGET_FILE:tetstream>' grid sphere --voxel 0.02 -o sphere.vdb && \
'$<TARGET_FILE:tetstream>' refine box.tets -o leaves.tets --grid sphere.vdb --split surface --min-length 0.05 \
  --report report.json && cat report.json")
set_tests_properties(cli.refine_grid_report PROPERTIES PASS_REGULAR_EXPRESSION "\"name\": \"grid\"")
add_test(NAME cli.refine_missing_input COMMAND tetstream refine no-such-file.tets -o x.tets)
set_tests_properties(cli.refine_missing_input PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.info_not_tets COMMAND tetstream info ${PROJECT_SOURCE_DIR}/README.md)
set_tests_properties(cli.info_not_tets PROPERTIES PASS_REGULAR_EXPRESSION "README.md: header, byte 0: bad magic")
add_subdirectory(fuzz)

# The installed package serves a project of a user's own (tests/consumer):
# install into a scratch prefix, configure, build and run the consumer. Not
# under the sanitizers, whose flags an installed static library would need
# its consumer to repeat.
if(NOT TETSTREAM_SANITIZE AND NOT TETSTREAM_SANITIZE_THREAD AND NOT TETSTREAM_FUZZ)
  set(consumer_dir ${CMAKE_CURRENT_BINARY_DIR}/work/consumer)
  add_test(NAME package.consumer
           COMMAND sh -c "rm -rf '${consumer_dir}' && mkdir -p '${consumer_dir}/run' && \
'${CMAKE_COMMAND}' --install '${PROJECT_BINARY_DIR}' --prefix '${consumer_dir}/prefix' > '${consumer_dir}/install.log' && \
'${CMAKE_COMMAND}' -S '${CMAKE_CURRENT_SOURCE_DIR}/consumer' -B '${consumer_dir}/build' \
  -G '${CMAKE_GENERATOR}' -DCMAKE_PREFIX_PATH='${consumer_dir}/prefix' -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER='${CMAKE_CXX_COMPILER}' > '${consumer_dir}/configure.log' && \
'${CMAKE_COMMAND}' --build '${consumer_dir}/build' > '${consumer_dir}/build.log' && \
'${consumer_dir}/build/stream_own_criterion' '${consumer_dir}/run'")
  set_tests_properties(package.consumer PROPERTIES PASS_REGULAR_EXPRESSION "consumer: [0-9]+ leaves .*, verified"
                                                   TIMEOUT 600)
endif()
