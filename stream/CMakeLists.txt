# stream: the chunked file format, the TBB pipeline, import/export, verify,
# and the command-line program over them.
find_package(CLI11 CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)

add_library(tetstream_stream STATIC
  src/tets_file.cpp
  src/chunk_payload.cpp
  src/atomic_file.cpp
  src/refine_stream.cpp
  src/refine_job.cpp
  src/gen_box.cpp
  src/import_mesh.cpp
  src/surface_mesh.cpp
  src/export_mesh.cpp
  src/verify.cpp
  src/describe.cpp)
add_library(tetstream::stream ALIAS tetstream_stream)
target_include_directories(tetstream_stream PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                         PRIVATE src)
set_target_properties(tetstream_stream PROPERTIES EXPORT_NAME stream)
target_link_libraries(tetstream_stream PUBLIC tetstream::core tetstream::criteria tetstream::grid_criteria TBB::tbb PRIVATE PkgConfig::XXHASH $<BUILD_INTERFACE:tetstream_warnings>)

add_executable(tetstream src/main.cpp src/demo.cpp src/selftest.cpp src/grid_commands.cpp)
target_include_directories(tetstream PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tetstream PRIVATE tetstream::stream CLI11::CLI11 nlohmann_json::nlohmann_json tetstream_warnings)
target_compile_definitions(tetstream PRIVATE TETSTREAM_VERSION="${PROJECT_VERSION}")
