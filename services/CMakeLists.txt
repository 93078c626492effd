# populated by later work
add_subdirectory(memory)
add_subdirectory(robot)
add_subdirectory(encoder)
add_subdirectory(reasoner)
add_subdirectory(action_expert)
add_subdirectory(tabletop)
