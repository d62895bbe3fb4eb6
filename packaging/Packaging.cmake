# What an installation holds beyond the tools and the pipelines' own files (CMakeLists.txt):
# the pipelines' bin.mk naming the installed tools, a man page per tool generated from its
# --help, the copyright and changelog; and the Debian package of all that ('make package':
# CPack's DEB generator, <build>/defrecon_<version>_<arch>.deb, installed into /usr).

# The installed pipelines find the tools installed with them: bin.mk, written at installation
# time, when the prefix is known (cmake --install --prefix, CPack's /usr), into DESTDIR if set.
install(CODE "set(DEFRECON_BIN_MK_IN \"${CMAKE_CURRENT_LIST_DIR}/bin.mk.in\")")
install(CODE [[
  set(DEFRECON_INSTALLED_BIN "${CMAKE_INSTALL_PREFIX}/bin")
  set(defrecon_bin_mk "$ENV{DESTDIR}${CMAKE_INSTALL_PREFIX}/share/defrecon/pipelines/bin.mk")
  message(STATUS "Installing: ${defrecon_bin_mk} (BIN: ${DEFRECON_INSTALLED_BIN}, else PATH)")
  file(READ "${DEFRECON_BIN_MK_IN}" defrecon_bin_mk_text)
  string(CONFIGURE "${defrecon_bin_mk_text}" defrecon_bin_mk_text @ONLY)
  file(WRITE "${defrecon_bin_mk}" "${defrecon_bin_mk_text}")
  list(APPEND CMAKE_INSTALL_MANIFEST_FILES "${defrecon_bin_mk}")
]])

# Man pages: help2man over each tool's --help and --version, gzipped as Debian wants (-9n: no
# name nor time stamp inside). Built with the tools when help2man is there (Debian package
# help2man, in the Makefile's DEB_PACKAGES); without it, installations have no man pages, nor
# do sanitized and fuzzing builds (their tools are no product).
find_program(HELP2MAN help2man)
# The one-line description of each tool (the man page's NAME, what whatis and apropos show).
set(defrecon_summary_objectdb "administer a defrecon object database")
set(defrecon_summary_sfm-template "build the templates of object folders (rectified sheet or COLMAP)")
set(defrecon_summary_mesh-and-flatten "mesh and flatten object templates into the object database")
set(defrecon_summary_index-vocab "build the recognition index of an object database")
set(defrecon_summary_recognize "find which database objects each photo may show")
set(defrecon_summary_detect-warp "detect recognised objects in photos with a deformable warp")
set(defrecon_summary_reconstruct "reconstruct in 3D the objects detected in photos")
set(defrecon_summary_synth-scene "render objects, photos and their ground truth from a scene specification")
set(defrecon_summary_evaluate "compare reconstruction results with their ground truth")
set(defrecon_summary_report "write the HTML report of a batch of reconstructions")
get_property(defrecon_tools GLOBAL PROPERTY DEFRECON_TOOLS)
if(HELP2MAN AND NOT DEFRECON_SANITIZE AND NOT DEFRECON_FUZZ)
  set(man_pages)
  foreach(tool ${defrecon_tools})
    set(summary ${defrecon_summary_${tool}})
    if(NOT summary)
      message(WARNING "packaging/Packaging.cmake: no defrecon_summary_${tool} for its man page")
      set(summary "a defrecon tool")
    endif()
    set(page ${CMAKE_BINARY_DIR}/man/${tool}.1)
    add_custom_command(OUTPUT ${page}.gz
      COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/man
      COMMAND ${HELP2MAN} --no-info --section=1 --name=${summary} --output=${page}
              $<TARGET_FILE:${tool}>
      COMMAND gzip -9nf ${page}
      DEPENDS ${tool}
      COMMENT "Man page of ${tool}"
      VERBATIM)
    list(APPEND man_pages ${page}.gz)
  endforeach()
  add_custom_target(man_pages ALL DEPENDS ${man_pages})
  install(FILES ${man_pages} DESTINATION share/man/man1)
elseif(NOT HELP2MAN)
  message(STATUS "help2man not found: no man pages (apt-get install help2man)")
endif()

# Debian's copyright file and changelog (a native package's: changelog.gz).
install(FILES ${CMAKE_CURRENT_LIST_DIR}/copyright DESTINATION share/doc/defrecon)
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/packaging/changelog.gz
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/packaging
  COMMAND gzip -9nc ${CMAKE_CURRENT_LIST_DIR}/changelog > ${CMAKE_BINARY_DIR}/packaging/changelog.gz
  DEPENDS ${CMAKE_CURRENT_LIST_DIR}/changelog
  COMMENT "Debian changelog")
add_custom_target(debian_changelog ALL DEPENDS ${CMAKE_BINARY_DIR}/packaging/changelog.gz)
install(FILES ${CMAKE_BINARY_DIR}/packaging/changelog.gz DESTINATION share/doc/defrecon)
file(STRINGS ${CMAKE_CURRENT_LIST_DIR}/changelog changelog_top LIMIT_COUNT 1)
if(NOT changelog_top MATCHES "^defrecon \\(${PROJECT_VERSION}\\) ")
  message(WARNING "packaging/changelog: its first entry is not version ${PROJECT_VERSION} "
                  "(project(VERSION)); add one")
endif()

# The Debian package. Its dependencies: the Debian packages of the shared libraries the tools
# link (dpkg-shlibdeps, from dpkg-dev), and the programs the tools and pipelines run.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME defrecon)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(DEFRECON_PACKAGE_MAINTAINER
    "defrecon maintainers <maintainers@users.noreply.defrecon.example>"
    CACHE STRING "Maintainer of the Debian package: Name <address>")
set(CPACK_PACKAGE_CONTACT ${DEFRECON_PACKAGE_MAINTAINER})
set(CPACK_DEBIAN_PACKAGE_MAINTAINER ${DEFRECON_PACKAGE_MAINTAINER})
# Installed into /usr, the prefix the pipelines' bin.mk names: staged with DESTDIR (rather than
# with a prefix inside CPack's staging folder, which bin.mk would name), so the install prefix
# is CPACK_INSTALL_PREFIX.
set(CPACK_SET_DESTDIR ON)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # defrecon_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# COLMAP: sfm-template's non-developable objects; make: the pipelines; python3: the summary
# job of CLUSTER=slurm (pipelines/slurm_summary.py).
set(CPACK_DEBIAN_PACKAGE_DEPENDS "colmap, make, python3")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "deformable 3D reconstruction of known objects from single photos")
# The extended description (the synopsis, its first line in the control file, is the summary).
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
"Photograph posters, magazines, cloth or plastic once, ingest them into a
SQLite object database, then reconstruct any number of them in 3D, in
millimetres and in the camera's frame, from single photos: vocabulary-tree
recognition, feature-based deformable surface detection with a
thin-plate-spline warp, and shape-from-template refined with Ceres.

The package holds the tools (objectdb, sfm-template, mesh-and-flatten,
index-vocab, recognize, detect-warp, reconstruct, synth-scene, evaluate,
report), the make pipelines that chain them over folders of objects and
photos (/usr/share/defrecon/pipelines), the JSON schemas of their files and
three.js for the batch report's 3D viewer (/usr/share/defrecon/report).")
include(CPack)
