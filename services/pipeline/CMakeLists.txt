# The whole step in one process, through the services' own stage classes.
add_library(lamem_pipeline STATIC inprocess_policy.cc)
target_link_libraries(lamem_pipeline PUBLIC lamem_encoder_stage lamem_memory_service lamem_reasoner_stage
  lamem_action_expert_stage lamem_robot)
