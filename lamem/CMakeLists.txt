# lamem_model: the model library behind lamem/model.h. It links the engine
# (lamem_nn) and the stages' model libraries, never the transport: nothing
# here speaks DDS (examples/ checks the symbols).
add_library(lamem_model STATIC model.cc)
target_include_directories(lamem_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lamem_model PUBLIC lamem_common
  PRIVATE lamem_encoder lamem_memory lamem_vault_store lamem_reasoner lamem_action_expert)
add_dependencies(lamem_model lamem_spm)  # the tokenizer's dlopen()ed SentencePiece shim

lamem_add_test(model_test SOURCES test/model_test.cc
               LIBS lamem_model)
# The committed default checkpoint against the PyTorch reference's actions.
lamem_add_test(checkpoint_parity_test SOURCES test/checkpoint_parity_test.cc
               LIBS lamem_model nlohmann_json::nlohmann_json)
