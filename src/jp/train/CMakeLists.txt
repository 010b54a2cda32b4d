include(EmbedConfigs)
jp_embed_configs(${CMAKE_CURRENT_BINARY_DIR}/embedded_configs.cpp ${PROJECT_SOURCE_DIR}/configs)
jp_add_library(train
  SOURCES ${CMAKE_CURRENT_BINARY_DIR}/embedded_configs.cpp embedded_config_lookup.cpp
          train_config.cpp optimizer_state.cpp adam_step.cpp warm_start.cpp lr_schedule.cpp
          simpl_evaluator.cpp communicator.cpp epoch_sums.cpp step_plan.cpp run_folder.cpp
          trainer_setup.cpp trainer.cpp
  PUBLIC_DEPS jp::models jp::serialize jp::losses jp::data jp::eval
  PRIVATE_DEPS nlohmann_json::nlohmann_json
  TORCH)
# The NCCL process group exists only in a CUDA LibTorch (Debian's is CPU-only).
if(TARGET torch_cuda)
  set(_jp_nccl_default ON)
else()
  set(_jp_nccl_default OFF)
endif()
option(JP_WITH_NCCL "Build the NCCL process group (needs a CUDA LibTorch)" ${_jp_nccl_default})
if(JP_WITH_NCCL)
  set_source_files_properties(communicator.cpp PROPERTIES COMPILE_DEFINITIONS JP_WITH_NCCL)
endif()
# adam_step.cpp's update loop is vectorised only without errno semantics for sqrt (its argument is
# never negative); the flag does not match the precompiled torch header, so the file goes without.
set_source_files_properties(adam_step.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno
                            SKIP_PRECOMPILE_HEADERS ON)
