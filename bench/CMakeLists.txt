# Benchmarks: print figures, assert nothing about speed.
add_executable(tetstream-bench-engine engine_throughput.cpp)
target_link_libraries(tetstream-bench-engine PRIVATE tetstream::core tetstream::criteria tetstream_warnings)

find_package(TBB CONFIG REQUIRED)
add_executable(tetstream-bench-grid grid_throughput.cpp)
target_link_libraries(tetstream-bench-grid PRIVATE tetstream::grid_criteria TBB::tbb tetstream_warnings)

add_executable(tetstream-bench-quality uniform_quality.cpp)
target_link_libraries(tetstream-bench-quality PRIVATE tetstream::core tetstream_warnings)

# The quality study's radius ratios by level (bench/quality.sh), of a leaves
# file or of VTK's tessellator on the same input and rule.
add_executable(tetstream-bench-quality-levels quality_levels.cpp)
target_link_libraries(tetstream-bench-quality-levels PRIVATE tetstream::stream tetstream_warnings)

if(TETSTREAM_PEER_VTK)
  find_package(VTK 9 QUIET COMPONENTS CommonCore FiltersCore)
  if(VTK_FOUND)
    message(STATUS "tetstream: VTK ${VTK_VERSION} found, building the vtkStreamingTessellator peer")
    target_sources(tetstream-bench-engine PRIVATE peer_vtk_streaming_tessellator.cpp)
    target_compile_definitions(tetstream-bench-engine PRIVATE TETSTREAM_PEER_VTK=1)
    target_link_libraries(tetstream-bench-engine PRIVATE VTK::CommonCore VTK::FiltersCore)
    target_sources(tetstream-bench-grid PRIVATE peer_vtk_grid.cpp peer_vtk_streaming_tessellator.cpp)
    target_compile_definitions(tetstream-bench-grid PRIVATE TETSTREAM_PEER_VTK=1)
    target_link_libraries(tetstream-bench-grid PRIVATE VTK::CommonCore VTK::FiltersCore)
    target_compile_definitions(tetstream-bench-quality-levels PRIVATE TETSTREAM_PEER_VTK=1)
    target_link_libraries(tetstream-bench-quality-levels PRIVATE VTK::CommonCore VTK::FiltersCore)
  else()
    message(STATUS "tetstream: VTK not found, the engine benchmark runs without its peer")
  endif()
endif()

# The surface cut from the leaves beside OpenVDB's volumeToMesh on the same grid.
add_executable(tetstream-bench-surface surface_compare.cpp)
target_link_libraries(tetstream-bench-surface PRIVATE tetstream::stream tetstream::grid_criteria tetstream_warnings)
