# lamem_transport: the vendor-neutral interface plus both DDS backends.
# Each backend is every .cc in its folder.
file(GLOB LAMEM_FASTDDS_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fastdds/*.cc)
file(GLOB LAMEM_CYCLONE_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cyclone/*.cc)
add_library(lamem_transport STATIC transport.cc discovery.cc ${LAMEM_FASTDDS_SRCS} ${LAMEM_CYCLONE_SRCS})
target_link_libraries(lamem_transport
  PUBLIC lamem_common
  PRIVATE lamem_idl_fastdds lamem_idl_cyclone)

# The conformance suite, for each vendor and vendor pair (value-parameterised),
# and what only one backend does, one file per backend.
lamem_add_test(transport_conformance_test SOURCES test/conformance_test.cc test/fastdds_intraprocess.cc
               LIBS lamem_transport TIMEOUT 600)
foreach(t fastdds cyclone)
  lamem_add_test(transport_${t}_test SOURCES test/${t}_test.cc test/fastdds_intraprocess.cc LIBS lamem_transport)
endforeach()
