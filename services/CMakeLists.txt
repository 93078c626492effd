# populated by later work
add_subdirectory(memory)
add_subdirectory(robot)
