jp_add_library(train
  SOURCES checkpoint_pickle.cpp checkpoint_archive.cpp checkpoint.cpp
  PUBLIC_DEPS jp::models
  TORCH)
