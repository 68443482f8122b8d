# weft_render: off-screen GL (OSMesa), ribbon meshes, images, step-by-step weaving guide.
file(GLOB_RECURSE WEFT_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
weft_dev_exclude(WEFT_RENDER_SOURCES)
add_library(weft_render STATIC ${WEFT_RENDER_SOURCES})
target_include_directories(weft_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                       PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(weft_render PUBLIC weft_core PRIVATE weft_osmesa PkgConfig::CAIRO ${CMAKE_DL_LIBS})
target_compile_options(weft_render PRIVATE -Wall -Wextra)
