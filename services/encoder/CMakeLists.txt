# lamem_encoder: ViT backbones, projector, SentencePiece prompt tokenizer.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SENTENCEPIECE REQUIRED IMPORTED_TARGET sentencepiece)

add_library(lamem_encoder STATIC vit.cc projector.cc tokenizer.cc image.cc encoder.cc)
target_link_libraries(lamem_encoder PUBLIC lamem_nn PRIVATE PkgConfig::SENTENCEPIECE opencv_core opencv_imgproc)
target_include_directories(lamem_encoder PRIVATE ${OpenCV_INCLUDE_DIRS})

lamem_add_test(encoder_test SOURCES test/encoder_test.cc LIBS lamem_encoder)
