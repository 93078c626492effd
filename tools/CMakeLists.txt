# Operator tools.
add_executable(lamem-echo lamem_echo.cc)
target_link_libraries(lamem-echo PRIVATE lamem_transport CLI11::CLI11)
