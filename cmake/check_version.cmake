# ctest `version_matches_changelog`: package.xml's version (the one version: CMakeLists.txt reads it) must equal
# the newest `## X.Y.Z` heading of CHANGELOG.md and, when given, the version this build was configured with.
#   cmake -DPACKAGE_XML=package.xml -DCHANGELOG=CHANGELOG.md [-DPROJECT_VERSION=X.Y.Z] -P cmake/check_version.cmake
include("${CMAKE_CURRENT_LIST_DIR}/package_version.cmake")
foreach(var PACKAGE_XML CHANGELOG)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "check_version.cmake: pass -D${var}=FILE")
  endif()
endforeach()
mlg_package_version("${PACKAGE_XML}" package_version)
file(STRINGS "${CHANGELOG}" headings REGEX "^## [0-9]+\\.[0-9]+\\.[0-9]+")
if(NOT headings)
  message(FATAL_ERROR "${CHANGELOG}: no `## X.Y.Z` heading")
endif()
list(GET headings 0 newest)
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" changelog_version "${newest}")
if(NOT changelog_version STREQUAL package_version)
  message(FATAL_ERROR "${PACKAGE_XML} says ${package_version} but the newest heading of ${CHANGELOG} is "
                      "'${newest}': give both the same version")
endif()
if(DEFINED PROJECT_VERSION AND NOT PROJECT_VERSION STREQUAL package_version)
  message(FATAL_ERROR "this build was configured as version ${PROJECT_VERSION} but ${PACKAGE_XML} says "
                      "${package_version}: reconfigure (CMakeLists.txt reads the version from package.xml)")
endif()
message(STATUS "version ${package_version}: package.xml, CHANGELOG.md and the build agree")
