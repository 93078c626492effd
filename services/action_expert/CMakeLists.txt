# lamem_action_expert: DiT, DDIM sampler, seeded noise, un-normalisation.
add_library(lamem_action_expert STATIC prng.cc ddim.cc dit.cc action_stats.cc action_expert.cc)
target_link_libraries(lamem_action_expert PUBLIC lamem_nn)

lamem_add_test(action_expert_test SOURCES test/action_expert_test.cc LIBS lamem_action_expert)

# The action expert service: its logic (shared with the in-process policy) and the executable.
add_library(lamem_action_expert_stage STATIC action_expert_stage.cc)
target_link_libraries(lamem_action_expert_stage PUBLIC lamem_action_expert lamem_service)
add_executable(lamem-action-expert action_expert_main.cc)
target_link_libraries(lamem-action-expert PRIVATE lamem_action_expert_stage)
lamem_add_test(engine_step_test SOURCES test/engine_step_test.cc
               LIBS lamem_encoder lamem_reasoner lamem_action_expert)
lamem_add_test(toy_policy_test SOURCES test/toy_policy_test.cc
               LIBS lamem_encoder lamem_reasoner lamem_action_expert lamem_memory)
