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
