# lamem_common: tensors, messages, validation, logging (no DDS).
add_library(lamem_common STATIC
  tensor.cc
  messages.cc
  log.cc
  status.cc
  domain_lock.cc
  validate.cc
  subprocess.cc
  crc32c.cc
  image_header.cc
)
target_include_directories(lamem_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lamem_common PUBLIC spdlog::spdlog Threads::Threads)

add_subdirectory(transport)

lamem_add_test(common_validate_test SOURCES test/validate_test.cc LIBS lamem_common)
lamem_add_test(subprocess_test SOURCES test/subprocess_test.cc LIBS lamem_common)
lamem_add_test(message_fields_test SOURCES test/message_fields_test.cc LIBS lamem_common)
lamem_add_test(crc32c_test SOURCES test/crc32c_test.cc LIBS lamem_common)

# lamem_nn: the model engine: its numeric core and weight files (nn/: Mat,
# GEMM, Linear, norms, attention, transformer block, safetensors) and what a
# checkpoint says (model/: config, checkpoint directory, dataset statistics,
# memory consumption and its rows). model/ uses nn/; nn/ knows no model.
add_library(lamem_nn STATIC
  nn/mat.cc
  nn/gemm.cc
  nn/linear.cc
  nn/norm.cc
  nn/activations.cc
  nn/attention.cc
  nn/transformer_block.cc
  nn/threads.cc
  nn/safetensors.cc
  model/checkpoint.cc
  model/dataset_statistics.cc
  model/config.cc
  model/memory_conditioning.cc
  model/memory_consumption.cc
  model/consumers/factory.cc
)
target_include_directories(lamem_nn PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lamem_nn PUBLIC lamem_common Eigen3::Eigen OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
if(dnnl_FOUND)
  target_link_libraries(lamem_nn PUBLIC DNNL::dnnl)
  target_compile_definitions(lamem_nn PRIVATE LAMEM_HAVE_DNNL=1)
endif()

lamem_add_test(nn_core_test SOURCES nn/test/nn_core_test.cc LIBS lamem_nn)
lamem_add_test(safetensors_test SOURCES nn/test/safetensors_test.cc LIBS lamem_nn)
lamem_add_test(config_test SOURCES model/test/config_test.cc LIBS lamem_nn)
lamem_add_test(memory_consumption_test SOURCES model/test/memory_consumption_test.cc LIBS lamem_nn)

# lamem_service: what every service process shares (runtime, queue, step cache).
add_library(lamem_service STATIC service/runtime.cc service/work_queue.cc service/tensor_mat.cc
  service/cli.cc service/openmp_env.cc)
target_link_libraries(lamem_service PUBLIC lamem_transport lamem_nn CLI11::CLI11)
lamem_add_test(service_bounds_test SOURCES service/test/bounds_test.cc LIBS lamem_service)
