# The robot side: a synthetic tabletop, CogACT's action ensemble and the DDS
# robot client that drives the pipeline.
add_library(lamem_robot STATIC scene.cc ensembler.cc action_space.cc robot_client.cc)
target_link_libraries(lamem_robot PUBLIC lamem_transport ${OpenCV_LIBS})
target_include_directories(lamem_robot PUBLIC ${OpenCV_INCLUDE_DIRS})

lamem_add_test(robot_test SOURCES test/robot_test.cc LIBS lamem_robot)

# The model in this process behind the robot's Policy interface (lamem/model.h).
add_library(lamem_inprocess STATIC inprocess_policy.cc)
target_link_libraries(lamem_inprocess PUBLIC lamem_robot lamem_model)

add_executable(lamem-sim sim_main.cc)
target_link_libraries(lamem-sim PRIVATE lamem_inprocess lamem_service nlohmann_json::nlohmann_json)
