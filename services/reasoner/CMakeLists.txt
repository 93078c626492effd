# lamem_reasoner: LLaMA-2 decoder and the latent memory weaver (eq. 9).
add_library(lamem_reasoner STATIC llama.cc weaver.cc)
target_link_libraries(lamem_reasoner PUBLIC lamem_nn)

lamem_add_test(reasoner_test SOURCES test/reasoner_test.cc LIBS lamem_reasoner)
