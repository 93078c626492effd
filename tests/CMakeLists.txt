# Integration tests: real processes over a real DDS domain (loopback only,
# one domain per test process; see support/test_domain.h). Unit tests live
# next to the code they test, in each module's test/ folder.
add_library(lamem_test_support STATIC support/test_domain.cc support/samples.cc)
target_include_directories(lamem_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lamem_test_support PUBLIC lamem_common GTest::gtest GTest::gtest_main Threads::Threads)

# lamem_add_test(<name> SOURCES ... LIBS ... [ENV ...])
function(lamem_add_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;ENV" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE lamem_test_support ${T_LIBS})
  add_test(NAME ${name} COMMAND ${name})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT}
    ENVIRONMENT "LAMEM_BIN_DIR=${CMAKE_BINARY_DIR}/bin;LAMEM_SOURCE_DIR=${PROJECT_SOURCE_DIR};${T_ENV}")
endfunction()

# No folder includes a folder that includes it back, and no product folder
# includes a test folder (scripts/folder_loops.py; --self-test proves it fails on a loop).
if(EXISTS /usr/bin/python3)
  add_test(NAME folder_loops_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/folder_loops.py ${PROJECT_SOURCE_DIR})
  add_test(NAME folder_loops_self_test COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/folder_loops.py --self-test)
endif()

# Registered after the tools exist (see the root CMakeLists.txt).
function(lamem_add_integration_tests)
  lamem_add_test(transport_interop_test SOURCES ${PROJECT_SOURCE_DIR}/tests/interop_test.cc LIBS lamem_transport TIMEOUT 600)
  add_dependencies(transport_interop_test lamem-echo)
  lamem_add_test(pipeline_test SOURCES ${PROJECT_SOURCE_DIR}/tests/pipeline_test.cc
                 ${PROJECT_SOURCE_DIR}/tests/support/pipeline_fixture.cc LIBS lamem_inprocess lamem_memory_service TIMEOUT 900)
  add_dependencies(pipeline_test lamem-encoder lamem-memory lamem-reasoner lamem-action-expert lamem_spm)
  lamem_add_test(bad_input_test SOURCES ${PROJECT_SOURCE_DIR}/tests/bad_input_test.cc
                 ${PROJECT_SOURCE_DIR}/tests/support/pipeline_fixture.cc LIBS lamem_inprocess TIMEOUT 600)
  add_dependencies(bad_input_test lamem-encoder lamem-memory lamem-reasoner lamem-action-expert lamem_spm)
  lamem_add_test(security_test SOURCES ${PROJECT_SOURCE_DIR}/tests/security_test.cc
                 ${PROJECT_SOURCE_DIR}/tests/support/pipeline_fixture.cc LIBS lamem_inprocess TIMEOUT 600)
  add_dependencies(security_test lamem-encoder lamem-memory lamem-reasoner lamem-action-expert lamem_spm
                   lamem-launch lamem-sim lamem-inspect)
  lamem_add_test(durability_test SOURCES ${PROJECT_SOURCE_DIR}/tests/durability_test.cc
                 ${PROJECT_SOURCE_DIR}/tests/support/pipeline_fixture.cc LIBS lamem_inprocess lamem_memory_service SQLite::SQLite3 TIMEOUT 600)
  add_dependencies(durability_test lamem-encoder lamem-memory lamem-reasoner lamem-action-expert lamem-inspect lamem_spm)
  lamem_add_test(replication_test SOURCES ${PROJECT_SOURCE_DIR}/tests/replication_test.cc
                 ${PROJECT_SOURCE_DIR}/tests/support/pipeline_fixture.cc LIBS lamem_inprocess lamem_memory_service TIMEOUT 600)
  add_dependencies(replication_test lamem-encoder lamem-memory lamem-reasoner lamem-action-expert lamem_spm)
endfunction()
