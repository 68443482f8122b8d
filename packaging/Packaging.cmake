# Install rules beyond the executable (app/CMakeLists.txt installs bin/weft) and the CPack .deb.
#
#   cmake --install build --prefix /tmp/x   -> bin/weft, share/applications/weft.desktop,
#        share/icons/hicolor/{scalable,256x256}/apps/weft.{svg,png}, share/weft/icons,
#        share/doc/weft/{README.md,LICENSE}
#   cd build && cpack -G DEB                 -> weft_<version>_<arch>.deb (prefix /usr)
# Runtime dependencies of the .deb come from dpkg-shlibdeps (the shared libraries weft links);
# the UI's font is recommended (ImGui falls back to its built-in font without it).
include(GNUInstallDirs)

# `make install` / cpack package what was built and do not first build every target (the test
# suites are not packaged and take long to compile): build weft first, then install or cpack.
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY ON)

set(WEFT_PKG_DIR ${CMAKE_CURRENT_LIST_DIR})
set(WEFT_ASSETS_DIR ${CMAKE_CURRENT_LIST_DIR}/../assets)

install(FILES ${WEFT_PKG_DIR}/weft.desktop DESTINATION ${CMAKE_INSTALL_DATADIR}/applications)
install(FILES ${WEFT_ASSETS_DIR}/icons/weft.svg DESTINATION ${CMAKE_INSTALL_DATADIR}/icons/hicolor/scalable/apps)
install(FILES ${WEFT_ASSETS_DIR}/icons/weft.png DESTINATION ${CMAKE_INSTALL_DATADIR}/icons/hicolor/256x256/apps)
install(DIRECTORY ${WEFT_ASSETS_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/weft
        FILES_MATCHING PATTERN "*.svg" PATTERN "*.png" PATTERN "*.obj" PATTERN "*.json")
install(FILES ${WEFT_PKG_DIR}/../README.md ${WEFT_PKG_DIR}/../LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)

set(CPACK_PACKAGE_NAME "weft")
set(CPACK_PACKAGE_VENDOR "weft developers")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Design woven 3D surfaces from flat curved ribbons")
set(CPACK_PACKAGE_DESCRIPTION
    "weft turns a target surface into ribbons whose woven equilibrium fits it (inverse design), \
and produces laser-cutter sheets, paper templates and a step-by-step weaving guide. \
Command-line tool and Dear ImGui desktop UI (also headless through OSMesa).")
set(CPACK_PACKAGE_HOMEPAGE_URL "https://example.invalid/weft")
set(CPACK_RESOURCE_FILE_LICENSE ${WEFT_PKG_DIR}/../LICENSE)
set(CPACK_PACKAGING_INSTALL_PREFIX "/usr")
set(CPACK_STRIP_FILES ON)
set(CPACK_GENERATOR "DEB")
set(CPACK_SOURCE_GENERATOR "TGZ")
set(CPACK_SOURCE_IGNORE_FILES "/build[^/]*/" "/\\\\.git/")

set(CPACK_DEBIAN_PACKAGE_MAINTAINER "weft developers <weft@example.invalid>")
set(CPACK_DEBIAN_PACKAGE_SECTION "graphics")
set(CPACK_DEBIAN_PACKAGE_PRIORITY "optional")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "fonts-dejavu-core")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "xvfb")
include(CPack)
