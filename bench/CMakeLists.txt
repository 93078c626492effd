# Benchmarks: not tests. Each prints ratios measured side by side in one run;
# results go in docs/PERFORMANCE.md with the command, machine and date.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/transport_bench.cc)
  add_executable(lamem-bench-transport transport_bench.cc)
  target_link_libraries(lamem-bench-transport PRIVATE lamem_transport CLI11::CLI11)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/engine_bench.cc)
  include(${CMAKE_CURRENT_SOURCE_DIR}/engine.cmake OPTIONAL)
endif()
add_executable(lamem-bench-pipeline pipeline_bench.cc)
target_link_libraries(lamem-bench-pipeline PRIVATE lamem_inprocess lamem_service CLI11::CLI11)
