# Operator tools.
add_executable(lamem-echo lamem_echo.cc)
target_link_libraries(lamem-echo PRIVATE lamem_transport CLI11::CLI11)

# lamem-launch: the whole pipeline as supervised processes on one host.
add_executable(lamem-launch lamem_launch.cc launch/supervisor.cc launch/domain_lock.cc)
target_link_libraries(lamem-launch PRIVATE lamem_common CLI11::CLI11 nlohmann_json::nlohmann_json)
