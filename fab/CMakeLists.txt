# weft_fab: planar ribbons, outlines, marks, splitting, nesting, cut plans and paper templates (mm).
# Files named *_cgal.cpp are the only ones that include CGAL headers (they are slow to compile).
file(GLOB_RECURSE WEFT_FAB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
weft_dev_exclude(WEFT_FAB_SOURCES)
add_library(weft_fab STATIC ${WEFT_FAB_SOURCES})
target_include_directories(weft_fab PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(weft_fab PUBLIC weft_core PRIVATE CGAL::CGAL PkgConfig::CAIRO TBB::tbb)
target_compile_options(weft_fab PRIVATE -Wall -Wextra)
