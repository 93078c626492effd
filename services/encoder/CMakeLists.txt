# lamem_encoder: ViT backbones, projector, SentencePiece prompt tokenizer.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SENTENCEPIECE REQUIRED IMPORTED_TARGET sentencepiece)

# SentencePiece is reached through a dlopen()ed shim (see spm_shim.cc), so
# no lamem binary links libsentencepiece directly.
add_library(lamem_spm MODULE spm_shim.cc)
target_link_libraries(lamem_spm PRIVATE PkgConfig::SENTENCEPIECE)
set_target_properties(lamem_spm PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin PREFIX "lib")

add_library(lamem_encoder STATIC vit.cc projector.cc tokenizer.cc spm.cc image.cc encoder.cc state_stats.cc
  state_projector.cc observation_encoder.cc)
target_link_libraries(lamem_encoder PUBLIC lamem_nn ${CMAKE_DL_LIBS} PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
add_dependencies(lamem_encoder lamem_spm)
target_include_directories(lamem_encoder PRIVATE ${OpenCV_INCLUDE_DIRS})

lamem_add_test(encoder_test SOURCES test/encoder_test.cc LIBS lamem_encoder)

# The encoder service: its logic and the executable.
add_library(lamem_encoder_stage STATIC encoder_stage.cc)
target_link_libraries(lamem_encoder_stage PUBLIC lamem_encoder lamem_service)
lamem_add_test(encoder_stage_test SOURCES test/encoder_stage_test.cc LIBS lamem_encoder_stage)
add_executable(lamem-encoder encoder_main.cc)
target_link_libraries(lamem-encoder PRIVATE lamem_encoder_stage)
