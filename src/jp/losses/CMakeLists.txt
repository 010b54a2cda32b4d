jp_add_library(losses
  SOURCES simpl_loss.cpp scene_loss.cpp training_loss.cpp
  PUBLIC_DEPS jp::models jp::data
  TORCH)
