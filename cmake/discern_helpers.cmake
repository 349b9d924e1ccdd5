# discern_cc_library(NAME <name> SRCS <files...> [HDRS ...] [DEPS <targets...>] [PRIVATE_DEPS ...])
#   Builds the static library discern_<name> with the alias discern::<name>. Include paths are rooted at the
#   repository top, so headers are included as "core/<module>/<file>.h". DEPS are PUBLIC (they appear in the
#   public headers); PRIVATE_DEPS stay inside the .cc files (PCL goes here).
function(discern_cc_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;HDRS;DEPS;PRIVATE_DEPS" ${ARGN})
  set(target discern_${ARG_NAME})
  if(ARG_SRCS)
    add_library(${target} STATIC ${ARG_SRCS} ${ARG_HDRS})
    target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
    target_link_libraries(${target} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  else()
    add_library(${target} INTERFACE ${ARG_HDRS})
    target_include_directories(${target} INTERFACE ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
    target_link_libraries(${target} INTERFACE ${ARG_DEPS})
  endif()
  add_library(discern::${ARG_NAME} ALIAS ${target})
endfunction()

# discern_cc_test(NAME <name> SRCS <files...> DEPS <targets...> [LABELS ...])
#   One gtest binary; every TEST in it becomes its own ctest entry. Tests that read ../shared/data get it from
#   the DISCERN_DATA_DIR environment variable and skip with a message when it is unset.
function(discern_cc_test)
  cmake_parse_arguments(ARG "" "NAME;TIMEOUT" "SRCS;DEPS;LABELS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SRCS})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} discern::testing GTest::gmock GTest::gtest_main)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  gtest_discover_tests(${ARG_NAME} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}")
endfunction()

# discern_cc_benchmark(NAME <name> SRCS <files...> DEPS <targets...>)
#   A Google Benchmark binary under tests/bench; built with the tests, run by hand or by scripts/bench.sh.
function(discern_cc_benchmark)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;DEPS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SRCS})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} benchmark::benchmark)
endfunction()
