# libFuzzer targets for weft's input parsers (see README). Configured alone (WEFT_FUZZ=ON returns
# from the top-level CMakeLists before any library): each target compiles just the sources it
# needs, with -fsanitize=fuzzer,address,undefined.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "WEFT_FUZZ needs clang: configure with CC=clang CXX=clang++")
endif()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)

set(WEFT_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
set(src ${CMAKE_SOURCE_DIR})
add_library(weft_fuzz_base INTERFACE)
target_include_directories(weft_fuzz_base INTERFACE ${src}/core/include ${src}/core/src ${src}/app)
target_link_libraries(weft_fuzz_base INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json)
target_compile_options(weft_fuzz_base INTERFACE ${WEFT_FUZZ_FLAGS})
target_link_options(weft_fuzz_base INTERFACE ${WEFT_FUZZ_FLAGS})

function(weft_fuzz_target name)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp ${src}/core/src/file_util.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE weft_fuzz_base)
endfunction()

weft_fuzz_target(fuzz_surface_obj ${src}/core/src/mesh_io.cpp)
weft_fuzz_target(fuzz_graph_network ${src}/core/src/mesh_io.cpp ${src}/core/src/ribbon_network.cpp)
weft_fuzz_target(fuzz_design_json ${src}/core/src/design_io.cpp)
weft_fuzz_target(fuzz_ui_script ${src}/app/gui/ui_script.cpp)
