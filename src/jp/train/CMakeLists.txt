jp_add_library(train
  SOURCES checkpoint_pickle.cpp checkpoint_archive.cpp checkpoint.cpp
          config_registry.cpp train_config.cpp lr_schedule.cpp simpl_evaluator.cpp trainer.cpp
  PUBLIC_DEPS jp::models jp::losses jp::data
  PRIVATE_DEPS yaml-cpp nlohmann_json::nlohmann_json
  TORCH)
