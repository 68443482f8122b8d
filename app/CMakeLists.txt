# weft executable: CLI subcommands (one file each, cmd_*.cpp) and the Dear ImGui UI (gui/).
file(GLOB WEFT_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(WEFT_BUILD_GUI)
  file(GLOB_RECURSE WEFT_GUI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gui/*.cpp)
  list(APPEND WEFT_APP_SOURCES ${WEFT_GUI_SOURCES})
endif()
add_executable(weft ${WEFT_APP_SOURCES})
target_include_directories(weft PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/generated)
# weft_build_info.hpp (WEFT_GIT_DESCRIBE for the bench records, app/bench_record.cpp): `git describe`
# of the source tree, refreshed at every build, rewritten only when it changes.
add_custom_target(weft_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/weft_build_info.hpp -P ${CMAKE_SOURCE_DIR}/cmake/WeftBuildInfo.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/weft_build_info.hpp
  VERBATIM)
add_dependencies(weft weft_build_info)
target_link_libraries(weft PRIVATE weft_fab weft_render weft_core CLI11::CLI11 TBB::tbb PkgConfig::CAIRO ${CMAKE_DL_LIBS})
if(WEFT_BUILD_GUI)
  target_compile_definitions(weft PRIVATE WEFT_HAS_GUI=1)
  target_link_libraries(weft PRIVATE PkgConfig::IMGUI glfw weft_osmesa)
endif()
target_compile_options(weft PRIVATE -Wall -Wextra)
install(TARGETS weft RUNTIME DESTINATION bin)
