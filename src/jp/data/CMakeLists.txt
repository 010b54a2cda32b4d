jp_add_library(data
  SOURCES scene_batch.cpp scene_targets.cpp scene_tensors.cpp collate.cpp flip_augmentation.cpp
          mapped_file.cpp scene_cache.cpp scene_dataset.cpp batch_loader.cpp pt_export.cpp
          cache_builder.cpp
  PUBLIC_DEPS jp::scene
  PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::XXHASH PkgConfig::ZSTD
  TORCH)
