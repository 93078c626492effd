# lamem_transport: the vendor-neutral interface plus both DDS backends.
add_library(lamem_transport STATIC
  transport.cc
  fastdds/fastdds_participant.cc
  fastdds/fastdds_convert.cc
  cyclone/cyclone_participant.cc
  cyclone/cyclone_convert.cc
)
target_link_libraries(lamem_transport
  PUBLIC lamem_common
  PRIVATE lamem_idl_fastdds lamem_idl_cyclone)

# Unit tests, one file per backend plus the shared conformance suite.
foreach(t fastdds cyclone)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test/${t}_test.cc)
    lamem_add_test(transport_${t}_test SOURCES test/${t}_test.cc LIBS lamem_transport)
  endif()
endforeach()
