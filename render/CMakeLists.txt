# weft_render: off-screen GL (OSMesa), ribbon meshes, images, step-by-step weaving guide.
file(GLOB_RECURSE WEFT_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)

# The GL 3.3 core loader (glad/gl.h, KHR/khrplatform.h, gl.c) is generated at build time by
# Debian's python3-glad (glad 2, packaging/install-deps.sh) from the Khronos XML it ships
# (--reproducible: no download). weft_render and the UI (app/gui) include <glad/gl.h>.
find_program(GLAD_EXECUTABLE glad REQUIRED)
set(WEFT_GLAD_DIR ${CMAKE_CURRENT_BINARY_DIR}/glad)
add_custom_command(
  OUTPUT ${WEFT_GLAD_DIR}/src/gl.c ${WEFT_GLAD_DIR}/include/glad/gl.h ${WEFT_GLAD_DIR}/include/KHR/khrplatform.h
  COMMAND ${GLAD_EXECUTABLE} --api gl:core=3.3 --extensions= --out-path ${WEFT_GLAD_DIR} --reproducible --quiet c
  COMMENT "Generating the GL 3.3 core loader (glad)"
  VERBATIM)

add_library(weft_render STATIC ${WEFT_RENDER_SOURCES} ${WEFT_GLAD_DIR}/src/gl.c)
target_include_directories(weft_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${WEFT_GLAD_DIR}/include
                                       PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(weft_render PUBLIC weft_core PRIVATE weft_osmesa PkgConfig::CAIRO ${CMAKE_DL_LIBS})
target_compile_options(weft_render PRIVATE -Wall -Wextra)
