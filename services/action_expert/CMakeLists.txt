# lamem_action_expert: DiT (+ the Table-4 ablations' policy-side memory tokens), DDIM sampler,
# seeded noise, un-normalisation.
add_library(lamem_action_expert STATIC prng.cc ddim.cc dit.cc policy_memory.cc action_stats.cc action_expert.cc)
target_link_libraries(lamem_action_expert PUBLIC lamem_nn)

lamem_add_test(action_expert_test SOURCES test/action_expert_test.cc LIBS lamem_action_expert)

# The action expert service: its logic and the executable.
add_library(lamem_action_expert_stage STATIC action_expert_stage.cc)
target_link_libraries(lamem_action_expert_stage PUBLIC lamem_action_expert lamem_service)
add_executable(lamem-action-expert action_expert_main.cc)
target_link_libraries(lamem-action-expert PRIVATE lamem_action_expert_stage)
# Table-4 ablations (memory.consumer policy_side / raw_retrieval): parity with the reference sampler.
lamem_add_test(action_expert_ablation_test SOURCES test/ablation_test.cc LIBS lamem_action_expert_stage)
if(EXISTS /usr/bin/python3)
  # Regenerates tests/fixtures/ablation with the PyTorch reference and compares (77 = no torch: skipped).
  add_test(NAME action_expert_ablation_fixtures_check
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/training/fixtures/make_ablation_fixtures.py
                   --check ${PROJECT_SOURCE_DIR}/tests/fixtures/ablation)
  set_tests_properties(action_expert_ablation_fixtures_check PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()
lamem_add_test(engine_step_test SOURCES test/engine_step_test.cc
               LIBS lamem_encoder lamem_reasoner lamem_action_expert)
lamem_add_test(toy_policy_test SOURCES test/toy_policy_test.cc
               LIBS lamem_encoder lamem_reasoner lamem_action_expert lamem_memory)
