# lamem_memory: LaMem-VLA memory modules (§3.3-3.4): vaults, curator,
# seeker, condenser and the per-episode MemoryModule.
add_library(lamem_memory STATIC
  vault.cc
  adaptive_pool.cc
  slot_mask.cc
  memory_dims.cc
  curator.cc
  seeker.cc
  condenser.cc
  memory_module.cc
)
target_include_directories(lamem_memory PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lamem_memory PUBLIC lamem_common lamem_nn)

lamem_add_test(memory_vault_test SOURCES test/vault_test.cc LIBS lamem_memory)
