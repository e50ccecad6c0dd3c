# Fuzz targets (fuzz_target.h). Always: each target's replay over the seed
# corpora make_seeds.sh generates and the regressions earlier campaigns
# found, as ctests. With TETSTREAM_FUZZ (clang, bash .ci/quickstart fuzz):
# the libFuzzer executables.
set(TETSTREAM_FUZZ_TARGETS tets_reader payload import options surface vdb)
set(fuzz_seeds ${CMAKE_CURRENT_BINARY_DIR}/seeds)
add_test(NAME fuzz.seeds COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.sh ${fuzz_seeds} $<TARGET_FILE:tetstream>)
set_tests_properties(fuzz.seeds PROPERTIES FIXTURES_SETUP fuzz_seeds)
foreach(target ${TETSTREAM_FUZZ_TARGETS})
  add_executable(fuzz_replay_${target} fuzz_${target}.cpp replay_main.cpp)
  target_link_libraries(fuzz_replay_${target} PRIVATE tetstream::stream tetstream_warnings)
  target_include_directories(fuzz_replay_${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/stream/src)
  add_test(NAME fuzz.replay_${target}
           COMMAND fuzz_replay_${target} ${fuzz_seeds}/${target} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
  set_tests_properties(fuzz.replay_${target} PROPERTIES FIXTURES_REQUIRED fuzz_seeds
                                                        PASS_REGULAR_EXPRESSION "replayed [1-9][0-9]* inputs"
                                                        ENVIRONMENT "${TETSTREAM_TEST_ENVIRONMENT}")
  if(TETSTREAM_FUZZ)
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    target_link_libraries(fuzz_${target} PRIVATE tetstream::stream)
    target_include_directories(fuzz_${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/stream/src)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
