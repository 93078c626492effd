# lamem_common: tensors, messages, validation, logging (no DDS).
add_library(lamem_common STATIC
  tensor.cc
  messages.cc
  log.cc
  status.cc
  validate.cc
  subprocess.cc
)
target_include_directories(lamem_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lamem_common PUBLIC spdlog::spdlog Threads::Threads)

add_subdirectory(transport)

lamem_add_test(common_validate_test SOURCES test/validate_test.cc LIBS lamem_common)
