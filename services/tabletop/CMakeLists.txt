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
)
target_include_directories(lamem_tabletop PUBLIC ${PROJECT_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(lamem_tabletop PUBLIC lamem_robot ${OpenCV_LIBS})

lamem_add_test(tabletop_expert_test SOURCES test/expert_test.cc LIBS lamem_tabletop)
