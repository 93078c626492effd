# lamem_reasoner: LLaMA-2 decoder and the latent memory weaver (eq. 9).
add_library(lamem_reasoner STATIC llama.cc weaver.cc)
target_link_libraries(lamem_reasoner PUBLIC lamem_nn)

lamem_add_test(reasoner_test SOURCES test/reasoner_test.cc LIBS lamem_reasoner)

# The reasoner service: its logic and the executable.
add_library(lamem_reasoner_stage STATIC reasoner_stage.cc unacked_writes.cc)
target_link_libraries(lamem_reasoner_stage PUBLIC lamem_reasoner lamem_service)
add_executable(lamem-reasoner reasoner_main.cc)
target_link_libraries(lamem-reasoner PRIVATE lamem_reasoner_stage)
# Table-4 ablations: S_t without memory, the memory rows forwarded to the action expert.
lamem_add_test(reasoner_ablation_test SOURCES test/reasoner_ablation_test.cc LIBS lamem_reasoner_stage)
lamem_add_test(memory_gate_test SOURCES test/memory_gate_test.cc LIBS lamem_reasoner_stage)
lamem_add_test(unacked_writes_test SOURCES test/unacked_writes_test.cc LIBS lamem_reasoner_stage)
