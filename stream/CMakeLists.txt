# stream: the chunked file format, the TBB pipeline, import/export, verify
# (src/, include/), and the command-line program over them (cli/).
find_package(CLI11 CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
find_package(ZLIB REQUIRED)  # compressed .vtu (import)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5-serial)  # .vtkhdf (export); the serial library, not MPI's

add_library(tetstream_stream STATIC
  src/tets_file.cpp
  src/chunk_payload.cpp
  src/atomic_file.cpp
  src/refine_stream.cpp
  src/refine_stream_instances.cpp
  src/refine_job.cpp
  src/gen_box.cpp
  src/mesh_chunker.cpp
  src/work_blocks.cpp
  src/dataset.cpp
  src/dataset_job.cpp
  src/merge.cpp
  src/import_mesh.cpp
  src/import_bounded.cpp
  src/vtu_arrays.cpp
  src/vtk_binary.cpp
  src/surface_mesh.cpp
  src/surface_refine.cpp
  src/surface_writer.cpp
  src/iso_surface.cpp
  src/smooth_mesh.cpp
  src/export_mesh.cpp
  src/vtkhdf_file.cpp
  src/verify.cpp
  src/describe.cpp)
add_library(tetstream::stream ALIAS tetstream_stream)
target_include_directories(tetstream_stream PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                         PRIVATE src)
set_target_properties(tetstream_stream PROPERTIES EXPORT_NAME stream)
target_link_libraries(tetstream_stream PUBLIC tetstream::core tetstream::criteria tetstream::grid_criteria TBB::tbb PRIVATE PkgConfig::XXHASH ZLIB::ZLIB PkgConfig::HDF5 $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> $<BUILD_INTERFACE:tetstream_warnings>)

# The command line: a table of subcommands (cli/main.cpp), one file each.
# The option tables and reports both programs share (tetstream and
# tetstream-mpi), compiled once.
add_library(tetstream_cli_common OBJECT cli/cli.cpp cli/report_json.cpp cli/refine_options.cpp cli/verify_options.cpp
                                        cli/export_options.cpp)
target_include_directories(tetstream_cli_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(tetstream_cli_common PUBLIC tetstream::stream CLI11::CLI11 nlohmann_json::nlohmann_json
                                           PRIVATE tetstream_warnings)
target_compile_definitions(tetstream_cli_common PUBLIC TETSTREAM_VERSION="${PROJECT_VERSION}")
add_executable(tetstream cli/main.cpp
  cli/command_gen.cpp cli/command_import.cpp cli/command_refine.cpp cli/command_refine_surface.cpp cli/command_surface.cpp cli/command_smooth.cpp cli/command_verify.cpp
  cli/command_export.cpp cli/command_grid.cpp cli/command_info.cpp cli/command_merge.cpp cli/command_demo.cpp
  cli/demo.cpp cli/grid_commands.cpp cli/selftest.cpp)
target_include_directories(tetstream PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cli ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tetstream PRIVATE tetstream_cli_common tetstream::stream CLI11::CLI11 nlohmann_json::nlohmann_json
                                        tetstream_warnings)

# The MPI driver (stream/mpi/), built when MPI is found: no MPI anywhere else.
option(TETSTREAM_MPI "Build tetstream-mpi when MPI is found" ON)
if(TETSTREAM_MPI)
  find_package(MPI COMPONENTS CXX QUIET)
endif()
if(TETSTREAM_MPI AND MPI_CXX_FOUND)
  add_executable(tetstream-mpi mpi/main.cpp mpi/unit_handout.cpp)
  target_include_directories(tetstream-mpi PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cli ${CMAKE_CURRENT_SOURCE_DIR}/mpi)
  target_link_libraries(tetstream-mpi PRIVATE tetstream_cli_common tetstream::stream CLI11::CLI11
                                              nlohmann_json::nlohmann_json MPI::MPI_CXX tetstream_warnings)
  install(TARGETS tetstream-mpi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  message(STATUS "tetstream: MPI found: building tetstream-mpi")
elseif(TETSTREAM_MPI)
  message(STATUS "tetstream: MPI not found: tetstream-mpi is not built (Debian: libopenmpi-dev)")
endif()
