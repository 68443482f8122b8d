# Catch2 v2 suites, one executable per library, registered with CTest test-by-test.
include(Catch)
add_library(weft_catch_main OBJECT catch_main.cpp)
target_link_libraries(weft_catch_main PUBLIC Catch2::Catch2)

set(WEFT_TEST_DEFS
  WEFT_SHARED_DIR="${WEFT_SHARED_DIR}"
  WEFT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  WEFT_BINARY="$<TARGET_FILE:weft>")

function(weft_add_suite name dir)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(${name} ${srcs} $<TARGET_OBJECTS:weft_catch_main>)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE Catch2::Catch2 ${ARGN})
  target_compile_definitions(${name} PRIVATE ${WEFT_TEST_DEFS})
  # Tests tagged [slow], [reference] (the paper's models) or [hard] get the CTest label "slow":
  # `ctest -LE slow` is the fast subset (the sanitizer job runs it).
  catch_discover_tests(${name} TEST_SPEC "~[slow]~[reference]~[hard]" TEST_PREFIX "${dir}: "
                       PROPERTIES TIMEOUT 900)
  catch_discover_tests(${name} TEST_SPEC "[slow],[reference],[hard]" TEST_PREFIX "${dir}: "
                       PROPERTIES TIMEOUT 900 LABELS slow)
endfunction()

weft_add_suite(weft_core_tests core weft_core TBB::tbb)
weft_add_suite(weft_fab_tests fab weft_fab weft_core)
weft_add_suite(weft_render_tests render weft_render weft_core)
weft_add_suite(weft_cli_tests cli weft_core)
if(TARGET weft_cli_tests)
  add_dependencies(weft_cli_tests weft)
  # the weft executable's process policies are tested in-process (test_process_policy.cpp)
  target_sources(weft_cli_tests PRIVATE ${CMAKE_SOURCE_DIR}/app/process_policy.cpp)
  target_include_directories(weft_cli_tests PRIVATE ${CMAKE_SOURCE_DIR}/app)
  target_link_libraries(weft_cli_tests PRIVATE ${CMAKE_DL_LIBS})
  if(WEFT_SANITIZE)
    # ASan + UBSan at -O1 run weft ~10x slower: the CLI tests' wall-clock limits scale by this
    # (tests/cli/run_process.hpp; the environment variable WEFT_TEST_TIME_SCALE overrides it).
    target_compile_definitions(weft_cli_tests PRIVATE WEFT_TEST_TIME_SCALE=10)
  endif()
endif()
