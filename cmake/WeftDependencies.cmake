# One small recipe per Debian package. Every target here is an IMPORTED or INTERFACE target.
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(NLopt REQUIRED)
find_package(Catch2 2 REQUIRED)
# Header-only: Spectra (Lanczos eigensolver, weft check).
find_package(Spectra 1.0 REQUIRED)

# CGAL 5.5 is header-only; keep it out of most translation units (it is slow to compile).
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL REQUIRED)

# CHOLMOD: Debian ships no CMake or pkg-config file for SuiteSparse 5.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
add_library(weft_cholmod INTERFACE)
target_include_directories(weft_cholmod INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(weft_cholmod INTERFACE ${CHOLMOD_LIBRARY})

pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

# OSMesa first, then GL (both export gl* symbols; OSMesa's must win for off-screen contexts).
find_library(OSMESA_LIBRARY OSMesa REQUIRED)
find_path(OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)
add_library(weft_osmesa INTERFACE)
target_include_directories(weft_osmesa INTERFACE ${OSMESA_INCLUDE_DIR})
target_link_libraries(weft_osmesa INTERFACE ${OSMESA_LIBRARY})

if(WEFT_BUILD_GUI)
  find_package(glfw3 3.3 REQUIRED)
  pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
endif()
