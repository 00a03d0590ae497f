# The package's version is written once, in package.xml: the top-level project() takes it from there, and the
# test `version_matches_changelog` (cmake/check_version.cmake) checks CHANGELOG.md's newest heading against it.
# Usable before project() and in script mode (cmake -P).
function(mlg_package_version package_xml out)
  file(READ "${package_xml}" xml)
  if(NOT xml MATCHES "<version>[ \t\r\n]*([0-9]+\\.[0-9]+\\.[0-9]+)[ \t\r\n]*</version>")
    message(FATAL_ERROR "${package_xml}: no <version>X.Y.Z</version>")
  endif()
  set(${out} "${CMAKE_MATCH_1}" PARENT_SCOPE)
endfunction()
