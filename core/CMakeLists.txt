# weft_core: geometry and I/O, graph -> ribbons, rod/crossing model, energies, solvers, stages, design files.
# Files named *_cgal.cpp are the only ones that include CGAL headers (they are slow to compile).
file(GLOB_RECURSE WEFT_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(weft_core STATIC ${WEFT_CORE_SOURCES})
target_include_directories(weft_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                     PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(weft_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE TBB::tbb weft_cholmod NLopt::nlopt CGAL::CGAL Spectra::Spectra)
target_compile_options(weft_core PRIVATE -Wall -Wextra)
