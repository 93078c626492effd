# Operator tools.
add_executable(lamem-echo lamem_echo.cc)
target_link_libraries(lamem-echo PRIVATE lamem_transport CLI11::CLI11)

# lamem-launch: the whole pipeline as supervised processes on one host.
add_executable(lamem-launch lamem_launch.cc launch/supervisor.cc)
target_link_libraries(lamem-launch PRIVATE lamem_nn CLI11::CLI11 nlohmann_json::nlohmann_json)

# lamem-inspect: DDS graph, topic echo, vault stores, retrieval timelines.
# Everything but main() is a library so inspect_test can call it directly.
add_library(lamem_inspect_lib STATIC
  lamem_inspect_cli.cc
  lamem_inspect_discovery.cc
  lamem_inspect_echo.cc
  lamem_inspect_format.cc
  lamem_inspect_record.cc
  lamem_inspect_timeline.cc
  lamem_inspect_vault.cc
)
target_include_directories(lamem_inspect_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lamem_inspect_lib PUBLIC lamem_transport lamem_vault_store CLI11::CLI11
  nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs)
add_executable(lamem-inspect lamem_inspect_main.cc)
target_link_libraries(lamem-inspect PRIVATE lamem_inspect_lib)

lamem_add_test(inspect_test SOURCES test/inspect_test.cc LIBS lamem_inspect_lib TIMEOUT 300)
add_dependencies(inspect_test lamem-inspect)

# lamem-reshard: moves memory vault stores from N shards to M (offline).
add_executable(lamem-reshard lamem_reshard.cc)
target_link_libraries(lamem-reshard PRIVATE lamem_memory_service CLI11::CLI11 SQLite::SQLite3)
lamem_add_test(reshard_test SOURCES test/reshard_test.cc LIBS lamem_memory_service)
add_dependencies(reshard_test lamem-reshard)
lamem_add_test(launch_test SOURCES test/launch_test.cc LIBS lamem_common nlohmann_json::nlohmann_json TIMEOUT 600)
add_dependencies(launch_test lamem-launch lamem-eval lamem-encoder lamem-memory lamem-reasoner lamem-action-expert lamem-sim lamem_spm)

# lamem-keys: DDS Security keystores (a bash script over Debian's openssl),
# copied next to the executables so build/bin holds every lamem command.
configure_file(lamem-keys ${CMAKE_BINARY_DIR}/bin/lamem-keys COPYONLY)
