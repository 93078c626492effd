# The whole step in one process, through the services' own stage classes.
add_library(lamem_pipeline STATIC inprocess_policy.cc)
target_link_libraries(lamem_pipeline PUBLIC lamem_encoder_stage lamem_memory_service lamem_reasoner_stage
  lamem_action_expert_stage lamem_robot)

# The committed default checkpoint against the PyTorch reference's actions.
lamem_add_test(checkpoint_parity_test SOURCES test/checkpoint_parity_test.cc LIBS lamem_pipeline nlohmann_json::nlohmann_json)
