# weft_fab: planar ribbons, outlines, marks, splitting, nesting, cut plans and paper templates (mm).
# Files named *_cgal.cpp are the only ones that include CGAL headers (they are slow to compile).
file(GLOB_RECURSE WEFT_FAB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
weft_dev_exclude(WEFT_FAB_SOURCES)
add_library(weft_fab STATIC ${WEFT_FAB_SOURCES})
target_include_directories(weft_fab PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(weft_fab PUBLIC weft_core PRIVATE CGAL::CGAL PkgConfig::CAIRO TBB::tbb)
target_compile_options(weft_fab PRIVATE -Wall -Wextra)
if(WEFT_SANITIZE)
  # UBSan's vptr check reports CGAL's arrangement DCEL downcasts (Arrangement_2_iterators.h,
  # reached from the Minkowski sums of the no-fit polygons) although the objects have the derived
  # type; the runtime suppression (tests/sanitize/ubsan.supp) did not catch them when the NFPs run
  # on TBB worker threads. The rest of UBSan and ASan stay on for this library.
  target_compile_options(weft_fab PRIVATE -fno-sanitize=vptr)
endif()
