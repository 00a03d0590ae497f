# ctest entry <test>_skips: lists the gtest cases that <test> skipped, with their reasons, from the report its
# main() wrote (test/unit/gtest_main.cpp). ctest shows this entry as skipped when any case skipped (it prints
# "[  SKIPPED ]": SKIP_REGULAR_EXPRESSION) and as passed when none did. The cases' failures are the business of
# <test>'s own entry, which fails on gtest's exit code alone, so no skip can hide a failure.
#   cmake -DTEST=NAME -DREPORT=FILE -P cmake/report_gtest_skips.cmake
if(NOT EXISTS "${REPORT}")
  message(FATAL_ERROR "${REPORT}: no skip report: ${TEST} did not run to its end (run it first: ctest -R ${TEST})")
endif()
file(STRINGS "${REPORT}" lines)
list(LENGTH lines count)
if(count EQUAL 0)
  message(STATUS "${TEST}: no case skipped")
  return()
endif()
foreach(line IN LISTS lines)
  string(FIND "${line}" "\t" tab)
  string(SUBSTRING "${line}" 0 ${tab} name)
  math(EXPR after "${tab} + 1")
  string(SUBSTRING "${line}" ${after} -1 why)
  message(STATUS "[  SKIPPED ] ${name}: ${why}")
endforeach()
message(STATUS "${TEST}: ${count} case(s) skipped; its other cases ran (see its own entry)")
