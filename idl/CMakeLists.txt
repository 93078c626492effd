# The wire types, generated for both vendors. Only the transport backends
# link these; nothing else in lamem sees a DDS type.
lamem_idl_generate(${CMAKE_CURRENT_SOURCE_DIR}/lamem.idl FAST_SRCS CYC_SRCS)

add_library(lamem_idl_fastdds STATIC ${FAST_SRCS})
# Both generators name their header lamem.h: include them as "fastdds/lamem.h" and "cyclone/lamem.h".
target_include_directories(lamem_idl_fastdds PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(lamem_idl_fastdds PUBLIC fastrtps fastcdr)
target_compile_options(lamem_idl_fastdds PRIVATE -w)

add_library(lamem_idl_cyclone STATIC ${CYC_SRCS})
target_include_directories(lamem_idl_cyclone PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(lamem_idl_cyclone PUBLIC CycloneDDS::ddsc)
target_compile_options(lamem_idl_cyclone PRIVATE -w)
