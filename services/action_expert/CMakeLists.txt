# lamem_action_expert: DiT, DDIM sampler, seeded noise, un-normalisation.
add_library(lamem_action_expert STATIC prng.cc ddim.cc dit.cc action_stats.cc action_expert.cc)
target_link_libraries(lamem_action_expert PUBLIC lamem_nn)

lamem_add_test(action_expert_test SOURCES test/action_expert_test.cc LIBS lamem_action_expert)
