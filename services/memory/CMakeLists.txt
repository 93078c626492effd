# lamem_memory: LaMem-VLA memory modules (§3.3-3.4): vaults, curator,
# seeker, condenser and the per-episode MemoryModule.
add_library(lamem_memory STATIC
  vault.cc
  adaptive_pool.cc
  slot_mask.cc
  slot_tail_block.cc
  memory_dims.cc
  curator.cc
  seeker.cc
  condenser.cc
  memory_module.cc
  time_code.cc
)
target_include_directories(lamem_memory PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lamem_memory PUBLIC lamem_common lamem_nn)

lamem_add_test(memory_vault_test SOURCES test/vault_test.cc LIBS lamem_memory)
lamem_add_test(memory_seeker_test SOURCES test/seeker_test.cc LIBS lamem_memory nlohmann_json::nlohmann_json)
lamem_add_test(memory_module_test SOURCES test/memory_module_test.cc LIBS lamem_memory nlohmann_json::nlohmann_json)
lamem_add_test(memory_parity_test SOURCES test/parity_test.cc LIBS lamem_memory nlohmann_json::nlohmann_json)

# Regenerates the fixtures with the PyTorch reference and compares them with
# the committed ones (skipped, code 77, where /usr/bin/python3 lacks torch).
if(EXISTS /usr/bin/python3)
  add_test(NAME memory_fixtures_check
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/training/fixtures/make_memory_fixtures.py
                   --check ${PROJECT_SOURCE_DIR}/tests/fixtures/memory)
  set_tests_properties(memory_fixtures_check PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()

# lamem_vault_store: the memory service's durable vaults (SQLite WAL + protobuf).
protobuf_generate_cpp(VAULT_STORE_PB_SRCS VAULT_STORE_PB_HDRS vault_store.proto)
add_library(lamem_vault_store STATIC vault_store.cc commit_log.cc store_precheck.cc ${VAULT_STORE_PB_SRCS})
target_include_directories(lamem_vault_store PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(lamem_vault_store PUBLIC lamem_memory protobuf::libprotobuf SQLite::SQLite3)
lamem_add_test(memory_vault_store_test SOURCES test/vault_store_test.cc LIBS lamem_vault_store)

# lamem_memory_service: the memory stage's logic (ordering, persistence, shards).
add_library(lamem_memory_service STATIC memory_service.cc memory_service_sync.cc)
target_link_libraries(lamem_memory_service PUBLIC lamem_vault_store lamem_service)

add_executable(lamem-memory memory_main.cc)
target_link_libraries(lamem-memory PRIVATE lamem_memory_service)

# Benchmark (not a test): one memory step at a config's sizes, random weights.
add_executable(lamem-bench-memory memory_bench.cc)
target_link_libraries(lamem-bench-memory PRIVATE lamem_memory CLI11::CLI11)
lamem_add_test(memory_service_test SOURCES test/memory_service_test.cc
               LIBS lamem_memory_service nlohmann_json::nlohmann_json)

# Benchmark (not a test): the store's per-step cost and what its checksums and commit log add.
add_executable(lamem-bench-store store_bench.cc)
target_link_libraries(lamem-bench-store PRIVATE lamem_vault_store CLI11::CLI11)
lamem_add_test(memory_replica_sync_test SOURCES test/replica_sync_test.cc
               LIBS lamem_memory_service nlohmann_json::nlohmann_json SQLite::SQLite3)
