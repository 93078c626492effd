# lamem_transport: the vendor-neutral interface plus both DDS backends.
# Each backend is every .cc in its folder.
file(GLOB LAMEM_FASTDDS_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fastdds/*.cc)
file(GLOB LAMEM_CYCLONE_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cyclone/*.cc)
add_library(lamem_transport STATIC transport.cc discovery.cc security.cc ${LAMEM_FASTDDS_SRCS} ${LAMEM_CYCLONE_SRCS})
# Cyclone's DDS Security plugins: Debian installs them off the library path.
find_path(LAMEM_CYCLONE_SECURITY_DIR libdds_security_auth.so
  PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE} /usr/local/lib
  NO_DEFAULT_PATH)
if(NOT LAMEM_CYCLONE_SECURITY_DIR)
  message(WARNING "Cyclone DDS Security plugins (libdds_security_auth.so) not found: --security will fail with Cyclone")
  set(LAMEM_CYCLONE_SECURITY_DIR "")
endif()
set_property(SOURCE cyclone/cyclone_security.cc APPEND PROPERTY COMPILE_DEFINITIONS
  LAMEM_CYCLONE_SECURITY_DIR="${LAMEM_CYCLONE_SECURITY_DIR}")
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
