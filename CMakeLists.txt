cmake_minimum_required(VERSION 3.25)
project(tetstream VERSION 0.1.0 DESCRIPTION "Out-of-core edge-based tetrahedral refinement" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TETSTREAM_WERROR "Treat compiler warnings as errors" OFF)
option(TETSTREAM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TETSTREAM_SANITIZE_THREAD "Build with ThreadSanitizer" OFF)
option(TETSTREAM_BUILD_TESTS "Build the Catch2 test suite" ON)
option(TETSTREAM_BUILD_BENCH "Build the benchmarks" ON)
option(TETSTREAM_PEER_VTK "Build the VTK peer benchmark when VTK is installed" ON)
option(TETSTREAM_FUZZ "Build the libFuzzer targets (clang; tests/fuzz)" OFF)
# Unity batches: every file of a target includes the same heavy headers
# (OpenVDB's take 6 s a file, CLI11's and Catch2's seconds more) and
# instantiates the same templates; batched, each batch pays once. The
# sources stay unity-safe (no two files of a target share a name at file
# scope). TETSTREAM_UNITY=OFF compiles each file alone: the tsan preset
# does, so each one is checked to stand alone (the tests are batched
# regardless, tests/CMakeLists.txt). Batched, the ci build took 309 s on
# two cores where it took 640 s.
option(TETSTREAM_UNITY "Compile the libraries and programs in unity batches" ON)
set(CMAKE_UNITY_BUILD ${TETSTREAM_UNITY})
set(CMAKE_UNITY_BUILD_BATCH_SIZE 8)

# Warnings for the project's own targets (not for third-party headers).
add_library(tetstream_warnings INTERFACE)
# -Wno-subobject-linkage: in a unity batch every .cpp is an included file,
# where GCC takes a class of the file's own with an anonymous-namespace
# member for a header's.
target_compile_options(tetstream_warnings INTERFACE -Wall -Wextra -Wshadow $<$<CXX_COMPILER_ID:GNU>:-Wno-subobject-linkage>
                                                    $<$<BOOL:${TETSTREAM_WERROR}>:-Werror>)

if(TETSTREAM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TETSTREAM_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TETSTREAM_SANITIZE_THREAD)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

include(GNUInstallDirs)
add_subdirectory(core)
add_subdirectory(criteria)
add_subdirectory(stream)

# The installed package: find_package(tetstream) gives tetstream::core,
# tetstream::criteria, tetstream::grid_criteria and tetstream::stream, and the
# tetstream program (stream/cmake/tetstreamConfig.cmake.in).
include(CMakePackageConfigHelpers)
install(TARGETS tetstream_core tetstream_criteria tetstream_grid_criteria tetstream_stream EXPORT tetstreamTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS tetstream RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY core/include/ criteria/include/ stream/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT tetstreamTargets NAMESPACE tetstream:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tetstream)
configure_package_config_file(stream/cmake/tetstreamConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/tetstreamConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tetstream)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/tetstreamConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/tetstreamConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/tetstreamConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tetstream)
if(TETSTREAM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(TETSTREAM_BUILD_TESTS)
  include(CTest)
  add_subdirectory(tests)
endif()
