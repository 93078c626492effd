# Training pipeline (Python, Debian python3-torch; docs/TRAINING.md). Nothing
# here is built: the smoke test runs training/train.py for 2 iterations and
# loads the exported checkpoint in the C++ engine (lamem-sim --inprocess).
# Skipped (code 77) where /usr/bin/python3 lacks torch.
if(EXISTS /usr/bin/python3 AND TARGET lamem-sim)
  add_test(NAME train_smoke_test
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test/train_smoke_test.py
                   --sim $<TARGET_FILE:lamem-sim>)
  # 106-182 s on the 2-core Zen 5 VM; about five times that on a 2-core Zen 1 VM (2.0 GHz, AVX2), where
  # 480 s was too little: the timeout guards against a hang, not a speed.
  set_tests_properties(train_smoke_test PROPERTIES TIMEOUT 1500 SKIP_RETURN_CODE 77)
endif()
# results_table.py needs only the standard library.
find_program(LAMEM_PYTHON3 python3)
if(LAMEM_PYTHON3)
  add_test(NAME results_table_test COMMAND ${LAMEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test/results_table_test.py)
  set_tests_properties(results_table_test PROPERTIES TIMEOUT 60)
endif()
# The per-frame policy stage: conversions, resume, export, and the engine running the export.
if(EXISTS /usr/bin/python3 AND TARGET lamem-record AND TARGET lamem-eval)
  add_test(NAME train_policy_test
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test/train_policy_test.py
                   --record $<TARGET_FILE:lamem-record> --eval $<TARGET_FILE:lamem-eval>)
  set_tests_properties(train_policy_test PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
endif()
