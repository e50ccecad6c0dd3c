# criteria: split criteria.
#   tetstream::criteria       header-only analytic criteria (core only)
#   tetstream::grid_criteria  criteria sampled from OpenVDB grids (core, OpenVDB)
add_library(tetstream_criteria INTERFACE)
add_library(tetstream::criteria ALIAS tetstream_criteria)
target_include_directories(tetstream_criteria INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                   $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(tetstream_criteria PROPERTIES EXPORT_NAME criteria)
target_link_libraries(tetstream_criteria INTERFACE tetstream::core)

# Debian's OpenVDB ships a Find module, no config package (shared/reference/environment.md);
# the installed tetstreamConfig.cmake looks there too.
set(TETSTREAM_OPENVDB_MODULE_DIR /usr/lib/x86_64-linux-gnu/cmake/OpenVDB CACHE PATH
    "Directory of OpenVDB's FindOpenVDB.cmake")
list(APPEND CMAKE_MODULE_PATH ${TETSTREAM_OPENVDB_MODULE_DIR})
find_package(OpenVDB REQUIRED)  # its FindTBB defines TBB::tbb
add_library(tetstream_grid_criteria STATIC src/grid_set.cpp src/widen_band.cpp src/band_exterior.cpp src/vdb_file_check.cpp src/field_criterion.cpp src/bricked_grid.cpp
            src/grid_inner_points.cpp)
add_library(tetstream::grid_criteria ALIAS tetstream_grid_criteria)
# Under the sanitizers, the two files that are OpenVDB's tools instantiated
# (reading and converting grids, fast sweeping: a few dozen lines of ours
# around them) are compiled uninstrumented: they are most of the sanitizer
# build's time, for OpenVDB's code. The checks of untrusted .vdb files
# (vdb_file_check.cpp) and everything that samples grids stay instrumented,
# and the fuzz preset (tests/fuzz) instruments all of it.
if(TETSTREAM_SANITIZE)
  set_source_files_properties(src/grid_set.cpp src/widen_band.cpp PROPERTIES COMPILE_OPTIONS "-fno-sanitize=all")
endif()
target_link_libraries(tetstream_grid_criteria PUBLIC tetstream::criteria OpenVDB::openvdb PRIVATE TBB::tbb $<BUILD_INTERFACE:tetstream_warnings>)
set_target_properties(tetstream_grid_criteria PROPERTIES EXPORT_NAME grid_criteria)
