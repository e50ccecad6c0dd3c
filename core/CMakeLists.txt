# core: geometry, edge order, subdivision templates, depth-first engine.
# Depends on the C++ standard library only.
add_library(tetstream_core STATIC
  src/breadth_first.cpp
  src/geometry.cpp
  src/kuhn_box.cpp
  src/tet_template_generator.cpp)
add_library(tetstream::core ALIAS tetstream_core)
target_include_directories(tetstream_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(tetstream_core PROPERTIES EXPORT_NAME core)
target_compile_features(tetstream_core PUBLIC cxx_std_20)
# Split decisions must be bit-identical wherever an edge is decided: no fused
# multiply-add in one inlined copy and not in another (docs/algorithm.md).
target_compile_options(tetstream_core PUBLIC -ffp-contract=off)
target_link_libraries(tetstream_core PRIVATE $<BUILD_INTERFACE:tetstream_warnings>)

add_executable(tetstream-generate-templates tools/generate_tet_templates.cpp)
target_link_libraries(tetstream-generate-templates PRIVATE tetstream::core tetstream_warnings)

# `cmake --build build --target regenerate-templates` rewrites the committed table.
add_custom_target(regenerate-templates
  COMMAND tetstream-generate-templates ${CMAKE_CURRENT_SOURCE_DIR}/include/tetstream/core/tet_templates.inc
  COMMENT "Regenerating core/include/tetstream/core/tet_templates.inc")
