cmake_minimum_required(VERSION 3.16)
project(liggghts_bpm CXX)

set(CMAKE_CXX_STANDARD 11)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
# The bond loop (bpm_bond_batch.h) vectorises only when sqrt needs no errno
# handling; -march=native lets it use the machine's widest vectors.
option(BPM_NATIVE "compile for the build machine's CPU (-march=native)" ON)
set(BPM_FAST_FLAGS -fno-math-errno)
if(BPM_NATIVE)
  list(APPEND BPM_FAST_FLAGS -march=native)
endif()

find_package(MPI REQUIRED COMPONENTS CXX)

find_path(LIGGGHTS_INCLUDE_DIR lammps.h PATHS /usr/include/liggghts
          DOC "directory holding LIGGGHTS's headers (lammps.h, bond.h, ...)")
find_library(LIGGGHTS_LIBRARY NAMES liggghts DOC "libliggghts.so")
if(NOT LIGGGHTS_INCLUDE_DIR OR NOT LIGGGHTS_LIBRARY)
  message(FATAL_ERROR "LIGGGHTS 3.8 headers/library not found: "
    "apt-get install --no-install-recommends libliggghts-dev libopenmpi-dev")
endif()

file(GLOB BPM_STYLE_SOURCES ${CMAKE_SOURCE_DIR}/src_plugin/*.cpp)

# the plugin: style files + glue that interposes LIGGGHTS's style selection
add_library(liggghts_bpm SHARED ${BPM_STYLE_SOURCES} src_plugin/plugin/bpm_plugin.cpp
            src_plugin/plugin/bpm_error_paths.cpp src_plugin/plugin/bpm_write_data.cpp)
target_include_directories(liggghts_bpm PUBLIC src_plugin src_plugin/plugin ${LIGGGHTS_INCLUDE_DIR})
target_link_libraries(liggghts_bpm PUBLIC ${LIGGGHTS_LIBRARY} MPI::MPI_CXX ${CMAKE_DL_LIBS})
target_compile_options(liggghts_bpm PRIVATE -Wall -Wno-unused-result -Wno-deprecated-declarations
                       ${BPM_FAST_FLAGS})

# the driver: plugin linked before libliggghts so its definitions come first
add_executable(liggghts-bpm src_plugin/plugin/liggghts_bpm_main.cpp)
target_link_libraries(liggghts-bpm PRIVATE liggghts_bpm ${LIGGGHTS_LIBRARY} MPI::MPI_CXX)
set_target_properties(liggghts-bpm PROPERTIES BUILD_RPATH "${CMAKE_BINARY_DIR}")

# the static solver's triangular solves (tools/liggghts_bpm/triangular.py loads it through ctypes):
# no -march=native and no fused multiply-add, so its numbers are the same on every x86-64 machine
add_library(bpm_static SHARED src_static/triangular_solve.cpp)
target_compile_options(bpm_static PRIVATE -Wall -ffp-contract=off)

# test-only: the same driver linked with libliggghts BEFORE the plugin, so the
# hook cannot fire; tests/test_plugin_loading.py checks that this fails loudly
add_executable(liggghts-bpm-mislinked src_plugin/plugin/liggghts_bpm_main.cpp)
target_link_libraries(liggghts-bpm-mislinked PRIVATE ${LIGGGHTS_LIBRARY} liggghts_bpm MPI::MPI_CXX)
set_target_properties(liggghts-bpm-mislinked PROPERTIES BUILD_RPATH "${CMAKE_BINARY_DIR}")

# kernel unit tests (no LIGGGHTS needed)
enable_testing()
find_package(GTest)
if(GTest_FOUND)
  # one GoogleTest executable per tests/kernel/test_<name>.cpp
  file(GLOB BPM_KERNEL_TESTS ${CMAKE_SOURCE_DIR}/tests/kernel/test_*.cpp)
  foreach(src ${BPM_KERNEL_TESTS})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_include_directories(${name} PRIVATE src_plugin)
    target_link_libraries(${name} PRIVATE GTest::gtest_main)
    target_compile_options(${name} PRIVATE ${BPM_FAST_FLAGS})
    string(REGEX REPLACE "^test_" "" test_name ${name})
    add_test(NAME ${test_name} COMMAND ${name})
  endforeach()
else()
  message(WARNING "GoogleTest not found: kernel unit tests not built "
                  "(apt-get install libgtest-dev)")
endif()
