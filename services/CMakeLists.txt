# populated by later work
add_subdirectory(memory)
