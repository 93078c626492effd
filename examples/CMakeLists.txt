# The README's embedding example: built in CI, run on the default checkpoint,
# its text checked against the README's, and free of any DDS symbol (the
# model library does not depend on the transport).
add_executable(lamem-embed embed.cc)
target_link_libraries(lamem-embed PRIVATE lamem_model)

add_test(NAME embed_example_runs
         COMMAND lamem-embed ${PROJECT_SOURCE_DIR}/checkpoints/tiny-tabletop
                 ${PROJECT_SOURCE_DIR}/tests/fixtures/checkpoint_parity/frame_00.png "place the yellow block on the blue plate"
                 -0.025 -0.17 0.205 0.056)
# Its first row: seven numbers (CMake's regex has no {n}).
string(REPEAT "[-0-9.e]+ " 7 row)
set_tests_properties(embed_example_runs PROPERTIES TIMEOUT 120 PASS_REGULAR_EXPRESSION "^${row}\n")
add_test(NAME embed_example_matches_readme
         COMMAND ${CMAKE_COMMAND} -DREADME=${PROJECT_SOURCE_DIR}/README.md -DEXAMPLE=${CMAKE_CURRENT_SOURCE_DIR}/embed.cc
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/readme_snippet_check.cmake)
add_test(NAME embed_example_has_no_dds
         COMMAND sh -c "nm -C \"$1\" | grep -E 'eprosima|dds_create|ddsi_' && exit 1; exit 0" sh $<TARGET_FILE:lamem-embed>)
