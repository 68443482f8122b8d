# weft_fab: planar ribbons, outlines, marks, splitting, nesting, cut plans and paper templates (mm).
# Files named *_cgal.cpp are the only ones that include CGAL headers (they are slow to compile).
file(GLOB_RECURSE WEFT_FAB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)

# DXF files are written with dxflib (Debian libdxflib-dev, GPL-2+); the single-stroke label font
# is the Hershey "futural" font of Debian's hershey-fonts-data, embedded at configure time so
# the program does not need the data package at run time.
pkg_check_modules(DXFLIB REQUIRED IMPORTED_TARGET dxflib)
find_file(WEFT_HERSHEY_FUTURAL futural.jhf PATHS /usr/share/hershey-fonts NO_DEFAULT_PATH REQUIRED
          DOC "Hershey simplex sans font (Debian package hershey-fonts-data)")
file(READ ${WEFT_HERSHEY_FUTURAL} WEFT_FUTURAL_JHF)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/futural_jhf.cpp.in
     "// Generated from ${WEFT_HERSHEY_FUTURAL} (hershey-fonts-data) by fab/CMakeLists.txt.\n"
     "namespace weft::fab::detail {\nextern const char* const kFuturalJhf;\n"
     "const char* const kFuturalJhf = R\"jhf(${WEFT_FUTURAL_JHF})jhf\";\n}\n")
configure_file(${CMAKE_CURRENT_BINARY_DIR}/futural_jhf.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/futural_jhf.cpp COPYONLY)

add_library(weft_fab STATIC ${WEFT_FAB_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/futural_jhf.cpp)
target_include_directories(weft_fab PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(weft_fab PUBLIC weft_core PRIVATE CGAL::CGAL PkgConfig::CAIRO PkgConfig::DXFLIB TBB::tbb)
target_compile_options(weft_fab PRIVATE -Wall -Wextra)
if(WEFT_SANITIZE)
  # UBSan's vptr check reports CGAL's arrangement DCEL downcasts (Arrangement_2_iterators.h,
  # reached from the Minkowski sums of the no-fit polygons) although the objects have the derived
  # type; the runtime suppression (tests/sanitize/ubsan.supp) did not catch them when the NFPs run
  # on TBB worker threads. The rest of UBSan and ASan stay on for this library.
  target_compile_options(weft_fab PRIVATE -fno-sanitize=vptr)
endif()
