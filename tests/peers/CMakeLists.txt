# jointpred against the official Python peers, pyarrow and the av2 devkit (peers.py): each case
# is one test; skipped (77) without <build>/venv (scripts/setup, tests/peers/requirements.txt).
set(JP_PEERS_PYTHON "${PROJECT_BINARY_DIR}/venv/bin/python" CACHE FILEPATH
    "Python with tests/peers/requirements.txt and av2 (scripts/setup makes <build>/venv)")
set(jp_peer_cases jointpred_reads_pyarrow pyarrow_reads_scenarios)
if(JP_WITH_TORCH)  # the cases that train a tiny model, predict and evaluate
  list(APPEND jp_peer_cases av2_reads_submissions av2_reads_cvae_submission av2_metrics
    av2_reads_experiment_submissions torch_loads_exports)
endif()
foreach(case IN LISTS jp_peer_cases)
  add_test(NAME Peers.${case}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh ${JP_PEERS_PYTHON}
                   ${CMAKE_CURRENT_SOURCE_DIR}/peers.py ${case} --bin $<TARGET_FILE:jointpred>
                   --source-dir ${PROJECT_SOURCE_DIR})
  set_tests_properties(Peers.${case} PROPERTIES SKIP_RETURN_CODE 77 LABELS "unit;peers"
                       TIMEOUT 600)
endforeach()
