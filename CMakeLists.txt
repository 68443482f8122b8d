# weft — woven 3D surfaces from flat curved ribbons. GPL-3.0-or-later.
cmake_minimum_required(VERSION 3.20)
project(weft VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

option(WEFT_BUILD_GUI "Build the Dear ImGui desktop UI" ON)
option(WEFT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(WEFT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# libFuzzer targets (tests/fuzz/README): a separate build dir configured with CC=clang
# CXX=clang++ -DWEFT_FUZZ=ON builds only the parsers they exercise (no CGAL, GL or cairo).
option(WEFT_FUZZ "Build only the libFuzzer targets in tests/fuzz (needs clang)" OFF)
if(WEFT_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()

# CTest must come before CGAL: CGAL's config switches BUILD_TESTING off.
include(CTest)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(WeftDependencies)

set(WEFT_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" CACHE PATH
    "Folder with the reference models (../shared); tests that need it are skipped when absent")

add_subdirectory(core)
add_subdirectory(fab)
add_subdirectory(render)
add_subdirectory(app)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
include(packaging/Packaging.cmake OPTIONAL)
