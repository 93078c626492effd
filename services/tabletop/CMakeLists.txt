# lamem_tabletop: the synthetic tabletop benchmark (world, kinematics,
# renderer, tasks, scripted experts, recorder, dataset statistics) and the
# lamem-eval / lamem-record tools. docs/TABLETOP.md describes it.
add_library(lamem_tabletop STATIC
  world.cc
  kinematics.cc
  renderer.cc
  task.cc
  tasks/pick_place.cc
  tasks/stack.cc
  tasks/restore.cc
  tasks/sequence.cc
  tasks/hidden.cc
  tasks/count.cc
  tasks/cue.cc
  env.cc
  expert.cc
  progress.cc
)
target_include_directories(lamem_tabletop PUBLIC ${PROJECT_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(lamem_tabletop PUBLIC lamem_robot ${OpenCV_LIBS})

lamem_add_test(tabletop_expert_test SOURCES test/expert_test.cc test/progress_test.cc LIBS lamem_tabletop)

add_executable(lamem-bench-tabletop bench_main.cc)
target_link_libraries(lamem-bench-tabletop PRIVATE lamem_tabletop CLI11::CLI11)

# Demonstrations (demo.proto) and their statistics.
protobuf_generate_cpp(DEMO_PB_SRCS DEMO_PB_HDRS demo.proto)
add_library(lamem_tabletop_data STATIC recorder.cc dataset_stats.cc ${DEMO_PB_SRCS})
target_include_directories(lamem_tabletop_data PUBLIC ${CMAKE_BINARY_DIR})
target_link_libraries(lamem_tabletop_data PUBLIC lamem_tabletop protobuf::libprotobuf nlohmann_json::nlohmann_json)

# The evaluator: policies through RunEpisode, the pipeline over DDS; and the
# on-policy (DAgger) recorder, which drives RunEpisode the same way.
add_library(lamem_tabletop_eval STATIC expert_policy.cc contact_sheet.cc eval_stats.cc memory_free.cc on_policy.cc)
target_link_libraries(lamem_tabletop_eval PUBLIC lamem_tabletop_data nlohmann_json::nlohmann_json)
add_executable(lamem-record record_main.cc)
target_link_libraries(lamem-record PRIVATE lamem_tabletop_eval lamem_inprocess CLI11::CLI11)
add_executable(lamem-eval eval_main.cc)
target_link_libraries(lamem-eval PRIVATE lamem_tabletop_eval lamem_inprocess lamem_service)

lamem_add_test(tabletop_env_test SOURCES test/env_test.cc LIBS lamem_tabletop)
lamem_add_test(tabletop_memory_bound_test SOURCES test/memory_bound_test.cc LIBS lamem_tabletop)
lamem_add_test(tabletop_replay_test SOURCES test/replay_test.cc test/on_policy_test.cc ${PROJECT_SOURCE_DIR}/tests/support/pipeline_fixture.cc
               LIBS lamem_tabletop_eval lamem_inprocess TIMEOUT 600)
add_dependencies(tabletop_replay_test lamem-encoder lamem-memory lamem-reasoner lamem-action-expert lamem_spm)
lamem_add_test(tabletop_recorder_test SOURCES test/recorder_test.cc LIBS lamem_tabletop_data)
