# Generates the Fast DDS and Cyclone DDS type support for one IDL file at
# build time. Generated sources land in the build tree, never in git.
#
#   lamem_idl_generate(<idl> <out_fastdds_srcs_var> <out_cyclone_srcs_var>)
find_program(FASTDDSGEN fastddsgen REQUIRED)
find_program(CYCLONE_IDLC idlc HINTS ${CycloneDDS_DIR}/../../../bin REQUIRED)

function(lamem_idl_generate idl out_fast out_cyc)
  get_filename_component(name ${idl} NAME_WE)
  set(fast_dir ${CMAKE_CURRENT_BINARY_DIR}/fastdds)
  set(cyc_dir ${CMAKE_CURRENT_BINARY_DIR}/cyclone)
  file(MAKE_DIRECTORY ${fast_dir} ${cyc_dir})
  # No -typeobject: Cyclone 0.10 rejects endpoints that carry XTypes info.
  set(fast_srcs ${fast_dir}/${name}.cxx ${fast_dir}/${name}PubSubTypes.cxx)
  add_custom_command(
    OUTPUT ${fast_srcs} ${fast_dir}/${name}.h ${fast_dir}/${name}PubSubTypes.h
    COMMAND ${FASTDDSGEN} -replace -d ${fast_dir} ${idl} > ${fast_dir}/fastddsgen.log
    DEPENDS ${idl}
    COMMENT "fastddsgen ${name}.idl"
    VERBATIM)
  add_custom_command(
    OUTPUT ${cyc_dir}/${name}.c ${cyc_dir}/${name}.h
    COMMAND ${CYCLONE_IDLC} -o ${cyc_dir} ${idl}
    DEPENDS ${idl}
    COMMENT "idlc ${name}.idl"
    VERBATIM)
  set(${out_fast} ${fast_srcs} PARENT_SCOPE)
  set(${out_cyc} ${cyc_dir}/${name}.c PARENT_SCOPE)
endfunction()
