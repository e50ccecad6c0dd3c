# criteria: split criteria (analytic now; OpenVDB-sampled ones build on core).
add_library(tetstream_criteria INTERFACE)
add_library(tetstream::criteria ALIAS tetstream_criteria)
target_include_directories(tetstream_criteria INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tetstream_criteria INTERFACE tetstream::core)
